"""The per-axis linear model of one IS-MPC iteration (paper Sect. III-B..E).

At time ``t_k`` and for one axis (x or y), with decision variables
``v = (Zdot, f)``, ``Zdot`` the C ZMP velocities [m/s] and ``f`` the F decision
footsteps [m] (those that touch down within the preview horizon), everything
the QP (6) and the feasibility region (Proposition 1) need is:

- ZMP samples ``z = z0 + delta L Zdot`` (``L`` lower-triangular ones) and
  moving-box centres ``mc = m_known + Md f`` (eq. (2));
- stability (4): ``g . Zdot + tD . f = x_u - alpha z0 - t_known``;
- kinematic (5): ``f_1 - f_0 in region_1`` and ``f_j - f_{j-1} in [lo_j, hi_j]``, j >= 2.

Both the QP (:mod:`ismpc_core.qp`) and the closed-form feasibility region
(:mod:`ismpc_core.feasibility`) are built from this one object, so that they
agree by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import ISMPCParams
from .stability import stability_row
from .zmp_constraint import centre_rows


@dataclass(frozen=True)
class HorizonTiming:
    """The axis-independent part of the model at ``t_k``: centre rows and stability row."""

    M: np.ndarray  # (C, n_p): mc(t_k + i delta) = M p, i = 1..C
    alpha: float
    g: np.ndarray  # (C,)
    t_row: np.ndarray  # (n_p,)

    @classmethod
    def at(
        cls, params: ISMPCParams, anchor_weights: np.ndarray, ramp_starts: np.ndarray,
        ramp_durations: np.ndarray, t_k: float,
    ) -> "HorizonTiming":
        times = t_k + params.sampling_time * np.arange(1, params.C + 1)
        M = centre_rows(anchor_weights, ramp_starts, ramp_durations, times)
        alpha, g, t_row = stability_row(params, anchor_weights, ramp_starts, ramp_durations, t_k)
        return cls(M, float(alpha), g, t_row)


@dataclass
class AxisModel:
    """Linear data of one axis at one time step (SI units)."""

    delta: float
    half_box: float  # d_z / 2 [m]
    z0: float  # current ZMP [m]
    m_known: np.ndarray  # (C,) centre contribution of the fixed footsteps [m]
    Md: np.ndarray  # (C, F) centre sensitivity to the decision footsteps
    alpha: float
    g: np.ndarray  # (C,)
    t_known: float  # tail contribution of the fixed footsteps [m]
    tD: np.ndarray  # (F,)
    stance: float  # f^0, the support foot [m]
    kin_lo: np.ndarray  # (F,) lower bounds of f_j - f_{j-1}; entry 0 unused (region)
    kin_hi: np.ndarray  # (F,)
    fhat: np.ndarray  # (F,) candidate footsteps [m]

    @property
    def C(self) -> int:
        return len(self.g)

    @property
    def F(self) -> int:
        return len(self.tD)

    @classmethod
    def build(
        cls,
        params: ISMPCParams,
        timing: "HorizonTiming",
        p: np.ndarray,
        fhat: np.ndarray,
        decision: np.ndarray,
        stance: float,
        kin_lo: np.ndarray,
        kin_hi: np.ndarray,
        z0: float,
        half_box: float,
    ) -> "AxisModel":
        """``p``: footstep vector (entries at ``decision`` are ignored), ``fhat``: the
        candidates of the decision footsteps; ``timing``: the axis-independent part."""
        M, alpha, g, t_row = timing.M, timing.alpha, timing.g, timing.t_row
        known = np.ones(len(p), dtype=bool)
        known[decision] = False
        pk = np.where(known, p, 0.0)
        return cls(
            delta=params.sampling_time,
            half_box=half_box,
            z0=float(z0),
            m_known=M @ pk,
            Md=M[:, decision],
            alpha=float(alpha),
            g=g,
            t_known=float(t_row @ pk),
            tD=t_row[decision],
            stance=float(stance),
            kin_lo=np.asarray(kin_lo, float),
            kin_hi=np.asarray(kin_hi, float),
            fhat=np.asarray(fhat, float),
        )

    def stability_rhs(self, x_u: float) -> float:
        """Right-hand side of ``g . Zdot + tD . f = rhs`` for the measured DCM [m]."""
        return x_u - self.alpha * self.z0 - self.t_known

    def zmp_weights(self) -> tuple[float, np.ndarray]:
        """``(w0, w)`` with ``g . Zdot = w . z - (sum w) z0``, ``z`` = ZMP samples 1..C.

        ``w_i = (g_i - g_{i+1}) / delta``, ``g_C = 0``: the stability constraint in
        terms of ZMP positions (method notes, Sect. 6); ``w0 = alpha - sum(w)`` is
        the total coefficient of the current ZMP ``z0``.
        """
        w = (self.g - np.append(self.g[1:], 0.0)) / self.delta
        return self.alpha - float(w.sum()), w
