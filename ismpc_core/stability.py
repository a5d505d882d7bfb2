"""Stability constraint with tails (paper Sect. III-C, eq. (4)); each tail's form is derived below.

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

Only the tail ``t`` depends on ``t_k`` (through the ramps' times relative to
``t_k``); ``alpha`` and ``g`` depend on the parameters alone.
:class:`StabilityConstraint` computes them, and the tail's ``t_k``-independent
factors, once for a plan and evaluates the tail at each ``t_k``;
:func:`stability_row` is the same computation in one call. As for the ZMP
centres (:mod:`ismpc_core.zmp_constraint`), only the ramps that move within
``[t_k + T_c, t_k + T_p]`` are evaluated: a complete ramp's coefficient is
``exp(-eta T_c)`` (its integral on ``[T_c, T_p]`` plus the hold), so the
complete ones fold into ``exp(-eta T_c) a_lo``, and later ramps are 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .params import ISMPCParams
from .zmp_constraint import AnchorRows, Held, RampTerms, RampWindow, held_window


def clip(x: np.ndarray, lo: float | np.ndarray, hi: float | np.ndarray) -> np.ndarray:
    """``min(max(x, lo), hi)`` elementwise: ``np.clip``'s result without its call overhead."""
    return np.minimum(np.maximum(x, lo), hi)


def exp_ramp_integrals(
    starts: np.ndarray, durations: np.ndarray, a: float, b: float, eta: float
) -> np.ndarray:
    """``eta int_a^b exp(-eta tau) sigma_m(tau) dtau`` for each ramp m (times relative to t_k)."""
    s, d = np.asarray(starts, float), np.asarray(durations, float)
    # linear part on [max(a, s), min(b, s + d)], with the antiderivative of
    # eta e^{-eta tau} (tau - s): G(tau) = -e^{-eta tau} ((tau - s) + 1 / eta)
    lo = clip(s, a, b)
    hi = clip(s + d, a, b)
    e_lo, e_hi = np.exp(-eta * lo), np.exp(-eta * hi)
    k = 1.0 / eta
    lin = (e_lo * ((lo - s) + k) - e_hi * ((hi - s) + k)) / d  # (G(hi) - G(lo)) / d
    # constant part (sigma = 1) on [max(a, s + d), b]; its lower end is ``hi``
    const = e_hi - np.exp(-eta * b)
    return lin + const


def zmp_velocity_gains(params: ISMPCParams) -> tuple[float, np.ndarray]:
    """``(alpha, g)`` of the stability constraint: the coefficients of the current ZMP and of the
    ZMP velocities, the same at every ``t_k`` [-], [s]."""
    eta, delta, C = params.eta, params.sampling_time, params.C
    lam = np.exp(-eta * delta)
    i = np.arange(C)
    if params.tail == "truncated":
        return 1.0, (1.0 - lam) * lam**i / eta
    if params.tail == "periodic":
        return 1.0, (1.0 - lam) * lam**i / (eta * (1.0 - lam**C))
    lamC = lam**C
    return 1.0 - lamC, (1.0 - lam) * lam**i / eta - delta * lamC


@dataclass(frozen=True)
class StabilityConstraint:
    """The stability constraint (4) of one plan, ``x_u^k = alpha z0 + g . Zdot + t(t_k) . p``.

    Built once (:meth:`for_plan`): ``alpha``, ``g`` and the tail's ``t_k``-independent factors;
    :meth:`tail_row` gives ``t(t_k)``.
    """

    params: ISMPCParams
    alpha: float  # [-]
    g: np.ndarray  # (C,) [s]
    ramp_starts: np.ndarray  # (N+1,) [s], absolute
    ramp_durations: np.ndarray  # (N+1,) [s]
    terms: RampTerms  # the N+2 anchors and the N+1 ramp increments, banded
    window: RampWindow
    n_p: int
    complete_factor: float  # exp(-eta T_c): the coefficient of a complete ramp (and of a_0)
    hold_factor: float  # exp(-eta T_p)

    @classmethod
    def for_plan(
        cls, params: ISMPCParams, anchor_weights: Any, ramp_starts: np.ndarray, ramp_durations: np.ndarray
    ) -> "StabilityConstraint":
        """``anchor_weights``: :class:`AnchorRows` (``FootstepPlan.anchor_rows``) or the dense ``W``."""
        alpha, g = zmp_velocity_gains(params)
        g.setflags(write=False)  # shared by every iteration's model
        eta = params.eta
        s, d = np.asarray(ramp_starts, float), np.asarray(ramp_durations, float)
        rows = AnchorRows.of(anchor_weights)
        return cls(params, float(alpha), g, s, d, RampTerms.of(rows), RampWindow.of(s, d), rows.n_p,
                   float(np.exp(-eta * params.control_horizon)), float(np.exp(-eta * params.preview_horizon)))

    def _ramps(self, t_k: float, held: Held) -> tuple[int, int, np.ndarray]:
        """The ramps that move within ``[t_k + T_c, t_k + T_p]`` and their starts [s] (``held``:
        :data:`ismpc_core.zmp_constraint.Held`)."""
        pr = self.params
        lo, hi = self.window.active(t_k + pr.control_horizon, t_k + pr.preview_horizon)
        if held is None:
            return lo, hi, self.ramp_starts[lo:hi]
        return held_window(lo, hi, self.ramp_starts, held)

    def tail_row(self, t_k: float, held: Held = None) -> np.ndarray:
        """``t`` at ``t_k`` [s]: the tail's coefficients of the footstep vector ``p`` (zero unless
        the tail is anticipative): ``eta int_{T_c}^inf exp(-eta tau) mc_tail(tau) dtau``."""
        return self.tail_row_and_columns(t_k, held)[0]

    def tail_row_and_columns(self, t_k: float, held: Held = None) -> tuple[np.ndarray, slice]:
        """:meth:`tail_row` and :meth:`columns` at ``t_k`` from one look-up of the window."""
        out = np.zeros(self.n_p)
        if self.params.tail != "anticipative":
            return out, slice(0, 0)
        lo, hi, starts = self._ramps(t_k, held)
        c0, c1, first, steps = self.terms.blocks(lo, hi)
        coef = self._ramp_coefficients(starts.tolist(), self.ramp_durations[lo:hi].tolist(), t_k)
        out[c0:c1] = self.complete_factor * first + np.array(coef) @ steps  # a_0 and the complete ramps: a_lo
        return out, slice(c0, c1)

    def _ramp_coefficients(self, starts: list[float], durations: list[float], t_k: float) -> list[float]:
        """Per ramp of the window (absolute ``starts`` [s], ``durations`` [s]), its tail
        coefficient: :func:`exp_ramp_integrals` on ``[T_c, T_p]`` plus the hold after ``T_p``.

        The same operations in the same order on Python floats (IEEE: the same bits; the clips as
        ``np.maximum``/``np.minimum`` choose) and one ``np.exp`` over both ends of every ramp
        (numpy's exp, not ``math.exp``, whose last bit may differ): the 2-4 ramps of a window cost
        ~25 ufunc calls on tiny arrays otherwise, several times the arithmetic."""
        pr = self.params
        Tc, Tp, eta = pr.control_horizon, pr.preview_horizon, pr.eta
        neg_eta, k = -eta, 1.0 / eta
        rel, los, his = [], [], []
        for st, d in zip(starts, durations):
            s = st - t_k
            lo = s if s > Tc else Tc
            lo = lo if lo < Tp else Tp
            hi = s + d
            hi = hi if hi > Tc else Tc
            hi = hi if hi < Tp else Tp
            rel.append(s)
            los.append(lo)
            his.append(hi)
        n = len(rel)
        e = np.exp(np.array([neg_eta * x for x in los] + [neg_eta * x for x in his])).tolist()
        e_b = self.hold_factor  # exp(-eta T_p): the same np.exp of the same argument
        out = []
        for i, (s, d, lo, hi) in enumerate(zip(rel, durations, los, his)):
            e_lo, e_hi = e[i], e[n + i]
            integ = (e_lo * ((lo - s) + k) - e_hi * ((hi - s) + k)) / d + (e_hi - e_b)
            f = (Tp - s) / d
            f = f if f > 0.0 else 0.0
            f = f if f < 1.0 else 1.0
            out.append(integ + self.hold_factor * f)
        return out

    def columns(self, t_k: float, held: Held = None) -> slice:
        """Columns of p outside which :meth:`tail_row` at ``t_k`` is zero."""
        pr = self.params
        if pr.tail != "anticipative":
            return slice(0, 0)
        lo, hi, _ = self._ramps(t_k, held)
        return slice(*self.terms.columns(lo, hi))


def stability_row(
    params: ISMPCParams,
    anchor_weights: Any,
    ramp_starts: np.ndarray,
    ramp_durations: np.ndarray,
    t_k: float,
) -> tuple[float, np.ndarray, np.ndarray]:
    """``(alpha, g, t)`` of the stability constraint at time ``t_k`` [s]."""
    sc = StabilityConstraint.for_plan(params, anchor_weights, ramp_starts, ramp_durations)
    return sc.alpha, sc.g, sc.tail_row(t_k)
