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
from functools import cached_property

import numpy as np

from .params import ISMPCParams
from .stability import StabilityConstraint
from .zmp_constraint import Held, MovingBoxCentres


@dataclass(frozen=True)
class HorizonTiming:
    """The axis-independent part of the model at ``t_k``: centre rows and stability row.

    ``alpha``, ``g`` and the ZMP-sample weights ``w0``, ``w`` (see :meth:`AxisModel.zmp_weights`)
    are the same at every ``t_k``; ``M`` and ``t_row`` move with it.
    """

    M: np.ndarray  # (C, n_p): mc(t_k + i delta) = M p, i = 1..C
    alpha: float
    g: np.ndarray  # (C,)
    t_row: np.ndarray  # (n_p,)
    w0: float  # [-] total stability weight of the current ZMP z0
    w: np.ndarray  # (C,) [-] stability weights of the ZMP samples z_1..z_C
    box_gain: float  # [-] sum |w|
    columns: slice | None = None  # columns of p outside which M and t_row are zero (None: not known)

    @classmethod
    def at(
        cls, params: ISMPCParams, anchor_weights: np.ndarray, ramp_starts: np.ndarray,
        ramp_durations: np.ndarray, t_k: float,
    ) -> "HorizonTiming":
        return Horizon(params, anchor_weights, ramp_starts, ramp_durations).at(t_k)


class Horizon:
    """What the horizon's model needs of one plan, prepared once; :meth:`at` gives the
    :class:`HorizonTiming` at ``t_k``."""

    def __init__(
        self, params: ISMPCParams, anchor_weights: np.ndarray, ramp_starts: np.ndarray, ramp_durations: np.ndarray
    ) -> None:
        self.centres = MovingBoxCentres.for_plan(params.sampling_time, params.C, anchor_weights, ramp_starts,
                                                 ramp_durations)
        self.stability = StabilityConstraint.for_plan(params, anchor_weights, ramp_starts, ramp_durations)
        g, alpha = self.stability.g, self.stability.alpha
        # g . Zdot = w . z - (sum w) z0 with w_i = (g_i - g_{i+1}) / delta, g_C = 0
        self.w = (g - np.append(g[1:], 0.0)) / params.sampling_time
        self.w0 = alpha - float(self.w.sum())
        self.box_gain = float(np.abs(self.w).sum())
        self.w.setflags(write=False)  # shared by every iteration's model

    @cached_property
    def weight_prefix_sums(self) -> tuple[list[float], list[float], float]:
        """``(W, WO, sum w)``: ``W[j] = sum_{i < j} w_i``, ``WO[j] = sum_{i < j} w_i o_i`` with the
        sample offsets ``o_i = (i + 1) delta`` [s] (j = 0..C), as Python floats: what
        :mod:`ismpc_core.timing_model` needs to sum ``w . sigma`` of one ramp in closed form."""
        w = self.w.tolist()
        o = self.centres.sample_offsets.tolist()
        W, WO = [0.0], [0.0]
        for wi, oi in zip(w, o):
            W.append(W[-1] + wi)
            WO.append(WO[-1] + wi * oi)
        return W, WO, W[-1]

    def dcm_row(self, t_k: float, held: Held = None) -> np.ndarray:
        """``w . M(t_k) + t_row(t_k)`` (n_p,) [-]: the coefficients of the footstep vector in the
        DCM's value when every ZMP sample sits at its box centre, the part of Proposition 1's
        bounds that moves with the timing (M's rows weighted without forming ``M``). ``held``: a
        ramp held back (:data:`ismpc_core.zmp_constraint.Held`)."""
        return self.centres.weighted_row(t_k, self.w, held) + self.stability.tail_row(t_k, held)

    def at(self, t_k: float, held: Held = None) -> HorizonTiming:
        """The model at plan time ``t_k`` [s]; ``held = (m, s)``: with ramp ``m`` starting ``s``
        seconds later than planned (a shortening decided in double support, docs/timing.md)."""
        st = self.stability
        M, a = self.centres.rows_and_columns(t_k, held)
        t_row, b = st.tail_row_and_columns(t_k, held)
        if b.stop <= b.start:
            span = a
        else:
            span = slice(min(a.start, b.start), max(a.stop, b.stop))
        return HorizonTiming(M, st.alpha, st.g, t_row, self.w0, self.w, self.box_gain, span)


@dataclass
class DecisionColumns:
    """The decision footsteps' columns of the horizon at ``t_k``: the same for both axes."""

    Md: np.ndarray  # (C, F) centre sensitivity to the decision footsteps, M[:, decision]
    tD: np.ndarray  # (F,) their tail coefficients, t_row[decision]
    gains: np.ndarray  # (F,) [-] d x_u / d f_j = Md^T w + tD (x_u written on the ZMP samples)

    @classmethod
    def of(cls, timing: HorizonTiming, decision: np.ndarray, span: slice | None = None) -> "DecisionColumns":
        """``span``: ``decision`` as a slice if the caller has it (consecutive footsteps): the same
        copies as the index array gives, cheaper. Indexing M's columns by an array gives a
        Fortran-ordered copy, and ``Md.T @ w`` rounds by its layout (BLAS): the slice is copied in
        that order too."""
        if span is None:
            Md, tD = timing.M[:, decision], timing.t_row[decision]
        else:
            Md, tD = timing.M[:, span].copy(order="F"), timing.t_row[span].copy()
        cols = cls(Md, tD, Md.T @ timing.w + tD)
        for a in (cols.Md, cols.tD, cols.gains):
            a.setflags(write=False)  # shared by the two axes' models
        return cols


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
    w0: float  # [-] see zmp_weights
    w: np.ndarray  # (C,) [-]
    box_gain: float  # [-] sum |w|
    footstep_gains: np.ndarray  # (F,) [-] d x_u / d f_j (see DecisionColumns)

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
        columns: DecisionColumns | None = None,
        fixed: np.ndarray | None = None,
    ) -> "AxisModel":
        """``p``: footstep vector (entries at ``decision`` are ignored), ``fhat``: the
        candidates of the decision footsteps; ``timing``: the axis-independent part, and
        ``columns`` its decision columns (computed here if not given); ``fixed``: ``p`` with the
        decision entries zeroed, if the caller has it (a float array of its own: read only)."""
        M, t_row = timing.M, timing.t_row
        if columns is None:
            columns = DecisionColumns.of(timing, decision)
        if fixed is None:
            pk = np.array(p, dtype=float)  # the fixed footsteps: p with the decision entries zeroed
            pk[decision] = 0.0
        else:
            pk = fixed
        span = timing.columns if timing.columns is not None else slice(None)
        # M and t_row vanish outside ``span``: the products cost O(horizon), not O(plan)
        M, t_row, pk = M[:, span], t_row[span], pk[span]
        return cls(
            delta=params.sampling_time,
            half_box=half_box,
            z0=float(z0),
            m_known=M @ pk,
            Md=columns.Md,
            alpha=timing.alpha,
            g=timing.g,
            t_known=float(t_row @ pk),
            tD=columns.tD,
            stance=float(stance),
            kin_lo=np.asarray(kin_lo, float),
            kin_hi=np.asarray(kin_hi, float),
            fhat=np.asarray(fhat, float),
            w0=timing.w0,
            w=timing.w,
            box_gain=timing.box_gain,
            footstep_gains=columns.gains,
        )

    def stability_rhs(self, x_u: float) -> float:
        """Right-hand side of ``g . Zdot + tD . f = rhs`` for the measured DCM [m]."""
        return x_u - self.alpha * self.z0 - self.t_known

    def zmp_weights(self) -> tuple[float, np.ndarray]:
        """``(w0, w)`` with ``g . Zdot = w . z - (sum w) z0``, ``z`` = ZMP samples 1..C.

        ``w_i = (g_i - g_{i+1}) / delta``, ``g_C = 0``: the stability constraint in
        terms of ZMP positions (summation by parts of ``g . Zdot`` with
        ``z_i = z0 + delta (zdot_0 + ... + zdot_{i-1})``); ``w0 = alpha - sum(w)`` is
        the total coefficient of the current ZMP ``z0``. Computed once per plan
        (:class:`Horizon`), as ``alpha`` and ``g`` do not depend on ``t_k``.
        """
        return self.w0, self.w
