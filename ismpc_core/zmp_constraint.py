"""Moving ZMP constraint (paper Sect. III-B, eq. (2)), linear in the footsteps.

The admissible ZMP region is a box of the footprint size ``d_z`` whose centre
moves along the anchors of the plan (feet midpoint, stance feet, final
midpoint) with piecewise-linear ramps sigma during each double support:

    mc(t) = a_0 + sum_m sigma_m(t) (a_m - a_{m-1}),
    sigma_m(t) = clip((t - t_s^m) / T_ds^m, 0, 1),

and, with ``a = W p`` (see :mod:`ismpc_core.plan`), ``mc(t) = row(t) . p``.
The constraint is ``|x_z(t) - mc(t)| <= d_z / 2``.

:class:`MovingBoxCentres` keeps the plan's constant factors (``a_0``'s row of
``W`` and the anchor increments) and evaluates ``M`` at the horizon's samples
``t_k + i delta``, i = 1..C; :func:`centre_rows` does it for any times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def ramps(times: np.ndarray, starts: np.ndarray, durations: np.ndarray) -> np.ndarray:
    """sigma_m(t) for every time (rows) and ramp (columns), in [0, 1]."""
    t = np.asarray(times, float)[:, None]
    return np.minimum(np.maximum((t - starts[None, :]) / durations[None, :], 0.0), 1.0)


def centre_rows(
    anchor_weights: np.ndarray, starts: np.ndarray, durations: np.ndarray, times: np.ndarray
) -> np.ndarray:
    """Matrix ``M`` with ``mc(times) = M p`` (shape: len(times) x len(p))."""
    W = anchor_weights
    sigma = ramps(times, starts, durations)
    return W[0][None, :] + sigma @ (W[1:] - W[:-1])


@dataclass(frozen=True)
class MovingBoxCentres:
    """``M(t_k)`` with ``mc(t_k + i delta) = M p``, i = 1..C, for one plan."""

    sample_offsets: np.ndarray  # (C,) i delta, i = 1..C [s]
    ramp_starts: np.ndarray  # (1, N+1) [s]
    ramp_durations: np.ndarray  # (1, N+1) [s]
    first_anchor: np.ndarray  # (1, n_p): W[0]
    anchor_steps: np.ndarray  # (N+1, n_p): W[1:] - W[:-1]

    @classmethod
    def for_plan(
        cls, delta: float, C: int, anchor_weights: np.ndarray, starts: np.ndarray, durations: np.ndarray
    ) -> "MovingBoxCentres":
        W = np.asarray(anchor_weights, float)
        return cls(delta * np.arange(1, C + 1), np.asarray(starts, float)[None, :],
                   np.asarray(durations, float)[None, :], W[0][None, :], W[1:] - W[:-1])

    def rows(self, t_k: float) -> np.ndarray:
        """``M`` at ``t_k`` [-], (C, n_p): the same as :func:`centre_rows` at ``t_k + i delta``."""
        t = (t_k + self.sample_offsets)[:, None]
        sigma = np.minimum(np.maximum((t - self.ramp_starts) / self.ramp_durations, 0.0), 1.0)
        return self.first_anchor + sigma @ self.anchor_steps
