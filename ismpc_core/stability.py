"""Stability constraint with tails (paper Sect. III-C, eq. (4); method notes Sect. 5).

Boundedness condition (3): ``x_u^k = eta int_{t_k}^inf exp(-eta (tau - t_k)) x_z(tau) dtau``.
With ``lam = exp(-eta delta)`` and a ZMP piecewise linear in the inputs
``Zdot = (xdot_z^k .. xdot_z^{k+C-1})`` it is written, for every tail, as the
affine relation

    x_u^k = alpha * x_z^k + g . Zdot + t . p          (p: footstep vector of the plan)

- ``anticipative`` (the paper's choice): after ``T_c`` the ZMP follows the
  moving-constraint centre ``mc`` through the plan's footsteps up to ``T_p``
  and stays at ``mc(T_p)`` afterwards (position form):
  ``alpha = 1 - lam^C``, ``g_i = (1 - lam) lam^i / eta - delta lam^C``,
  ``t . p = eta int_{T_c}^inf exp(-eta tau) mc_tail(tau) dtau``;
- ``truncated``: the ZMP stays at ``x_z^{k+C}``: ``alpha = 1``, ``g_i = (1 - lam) lam^i / eta``;
- ``periodic``: the inputs repeat with period ``C``:
  ``alpha = 1``, ``g_i = (1 - lam) lam^i / (eta (1 - lam^C))``.
"""

from __future__ import annotations

import numpy as np

from .params import ISMPCParams


def exp_ramp_integrals(
    starts: np.ndarray, durations: np.ndarray, a: float, b: float, eta: float
) -> np.ndarray:
    """``eta int_a^b exp(-eta tau) sigma_m(tau) dtau`` for each ramp m (times relative to t_k)."""
    s, d = np.asarray(starts, float), np.asarray(durations, float)
    # linear part on [max(a, s), min(b, s + d)]
    lo = np.clip(s, a, b)
    hi = np.clip(s + d, a, b)

    def G(tau: np.ndarray) -> np.ndarray:  # antiderivative of eta e^{-eta tau} (tau - s)
        return -np.exp(-eta * tau) * ((tau - s) + 1.0 / eta)

    lin = (G(hi) - G(lo)) / d
    # constant part (sigma = 1) on [max(a, s + d), b]
    c_lo = np.clip(s + d, a, b)
    const = np.exp(-eta * c_lo) - np.exp(-eta * b)
    return lin + const


def stability_row(
    params: ISMPCParams,
    anchor_weights: np.ndarray,
    ramp_starts: np.ndarray,
    ramp_durations: np.ndarray,
    t_k: float,
) -> tuple[float, np.ndarray, np.ndarray]:
    """``(alpha, g, t)`` of the stability constraint at time ``t_k`` [s]."""
    eta, delta, C = params.eta, params.sampling_time, params.C
    lam = np.exp(-eta * delta)
    i = np.arange(C)
    n_p = anchor_weights.shape[1]
    if params.tail == "truncated":
        return 1.0, (1.0 - lam) * lam**i / eta, np.zeros(n_p)
    if params.tail == "periodic":
        return 1.0, (1.0 - lam) * lam**i / (eta * (1.0 - lam**C)), np.zeros(n_p)
    lamC = lam**C
    g = (1.0 - lam) * lam**i / eta - delta * lamC
    Tc, Tp = params.control_horizon, params.preview_horizon
    s = np.asarray(ramp_starts, float) - t_k
    d = np.asarray(ramp_durations, float)
    integ = exp_ramp_integrals(s, d, Tc, Tp, eta)
    hold = np.exp(-eta * Tp) * np.clip((Tp - s) / d, 0.0, 1.0)
    W = anchor_weights
    t_row = W[0] * np.exp(-eta * Tc) + (integ + hold) @ (W[1:] - W[:-1])
    return 1.0 - lamC, g, t_row
