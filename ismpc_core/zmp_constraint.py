"""Moving ZMP constraint (paper Sect. III-B, eq. (2)), linear in the footsteps.

The admissible ZMP region is a box of the footprint size ``d_z`` whose centre
moves along the anchors of the plan (feet midpoint, stance feet, final
midpoint) with piecewise-linear ramps sigma during each double support:

    mc(t) = a_0 + sum_m sigma_m(t) (a_m - a_{m-1}),
    sigma_m(t) = clip((t - t_s^m) / T_ds^m, 0, 1),

and, with ``a = W p`` (see :mod:`ismpc_core.plan`), ``mc(t) = row(t) . p``.
The constraint is ``|x_z(t) - mc(t)| <= d_z / 2``.
"""

from __future__ import annotations

import numpy as np


def ramps(times: np.ndarray, starts: np.ndarray, durations: np.ndarray) -> np.ndarray:
    """sigma_m(t) for every time (rows) and ramp (columns), in [0, 1]."""
    t = np.asarray(times, float)[:, None]
    return np.clip((t - starts[None, :]) / durations[None, :], 0.0, 1.0)


def centre_rows(
    anchor_weights: np.ndarray, starts: np.ndarray, durations: np.ndarray, times: np.ndarray
) -> np.ndarray:
    """Matrix ``M`` with ``mc(times) = M p`` (shape: len(times) x len(p))."""
    W = anchor_weights
    sigma = ramps(times, starts, durations)
    return W[0][None, :] + sigma @ (W[1:] - W[:-1])
