"""The exact F^k data of one sample's state at other plan times: what the step-timing search evaluates.

The search (:mod:`ismpc_core.timing`) checks candidate touch-downs against the F^k data of the QP
that would be solved at the shifted plan clock ``t_plan = t_k + d``. Those data are (per axis,
:class:`~ismpc_core.feasibility.AxisFeasibility`) functions of ``row(t_plan) = w . M(t_plan) +
t_row(t_plan)`` (:meth:`ismpc_core.axis_model.Horizon.dcm_row`), and ``row`` is, over the
ramps ``m`` of the plan that can move within the horizon at any ``d`` of the search,

    row(t) = S a_lo + sum_m coef_m(t) (a_{m+1} - a_m),
    coef_m(t) = sum_i w_i sigma_m(t + i delta) + eta int_{T_c}^{T_p} e^{-eta tau} sigma_m(t + tau) dtau
                + e^{-eta T_p} sigma_m(t + T_p),

with ``S = sum_i w_i + exp(-eta T_c)`` (the complete ramps, folded into the anchor ``a_lo``
where the earliest of them ends). Only the ``coef_m`` (a few numbers) depend on the timing. So
:class:`ShiftedFeasibility` forms, once per sample, everything else: the ramp window for the
whole range of ``d``, the products of the anchors and increments with the footstep vector
(``row . p`` is then ``S (a_lo . p) + coef . (steps p)``), the decision footsteps' columns; an
evaluation at one ``d`` is then the ``coef_m`` and a few scalar sums (Python floats: the
vectors have 2-5 entries). The values equal ``AxisFeasibility.from_dcm_row(Horizon.dcm_row(...))``
up to the summation order (within 1e-15 m here; ``tests/test_timing_model.py``).
"""

from __future__ import annotations

import bisect
import math
from typing import Callable

import numpy as np

from .axis_model import Horizon
from .feasibility import AxisFeasibility

Pair = tuple[AxisFeasibility, AxisFeasibility]
#: windows of ramps (with their footsteps) a ``windows`` cache keeps before it starts afresh
WINDOWS_KEPT = 8


class ShiftedFeasibility:
    """Both axes' F^k data of one state at plan times ``t_plan`` in ``[t_first, t_last]`` [s].

    ``p``: the footstep vectors (2, n_p) [m] (decision entries ignored); ``z0``, ``stance``,
    ``half_box``: per axis (x, y) [m]; ``decision(t_plan)``: the decision footsteps' indices into
    ``p`` at that plan time; ``kin_boxes(F)``: the (2, F) lower and upper bounds of the later
    footsteps' displacements (entry 0 unused) when there are ``F`` decision footsteps.

    ``windows``: a cache (one per controller and plan: ``ISMPC``'s) of what does not depend on the
    sample: the horizon's constants, and per window of ramps and footstep vector the window's
    columns, their products with the footsteps and the decision sets' data (a decision set
    fixes its step, hence ``kin_boxes``' bounds), so that consecutive samples of a step do not
    form them again. The values are those formed afresh, bit for bit."""

    def __init__(
        self, horizon: Horizon, t_first: float, t_last: float, p: np.ndarray, z0: tuple[float, float],
        stance: tuple[float, float], half_box: tuple[float, float],
        decision: Callable[[float], np.ndarray], kin_boxes: Callable[[int], tuple[np.ndarray, np.ndarray]],
        held: int | None = None, windows: dict | None = None,
    ) -> None:
        centres, stab = horizon.centres, horizon.stability
        pr = stab.params
        constants = windows.get("horizon") if windows is not None else None
        if constants is None:  # the horizon's own: the same for every sample of the plan
            tail = pr.tail == "anticipative"
            W, WO, W_all = horizon.weight_prefix_sums
            constants = (centres.sample_offsets.tolist(), W, WO, W_all, tail,
                         W_all + (stab.complete_factor if tail else 0.0),
                         (pr.eta, pr.control_horizon, pr.preview_horizon, stab.hold_factor,
                          math.exp(-pr.eta * pr.preview_horizon)),
                         float(centres.sample_offsets[0]), float(centres.sample_offsets[-1]))
            if windows is not None:
                windows["horizon"] = constants
        self._const = constants  # (unpacked where used: a few attributes are cheaper to set and read)
        lo, hi = centres.window.active(t_first + constants[7], t_last + constants[8])
        if constants[4]:  # the anticipative tail
            lo_t, hi_t = stab.window.active(t_first + pr.control_horizon, t_last + pr.preview_horizon)
            lo, hi = min(lo, lo_t), max(hi, hi_t)
        if held is not None:  # the running double-support ramp keeps its timing: always in the window
            lo, hi = min(lo, held), max(hi, held + 1)
        self._held = None if held is None else held - lo  # its position in the window
        self._p = np.asarray(p, dtype=float)
        # what depends only on the window and the footsteps: the same for the samples of a step
        key = (lo, hi, self._p.tobytes())
        window = windows.get(key) if windows is not None else None
        if window is None:
            c0, c1, first, steps = centres.terms.blocks(lo, hi)
            pw = self._p[:, c0:c1]  # (2, c1 - c0)
            window = (c0, c1, centres.ramp_starts[lo:hi].tolist(), centres.ramp_durations[lo:hi].tolist(),
                      first.tolist(), steps.tolist(),
                      (pw @ first).tolist(),  # a_lo . p per axis
                      (steps @ pw.T).tolist(),  # (ramps, 2): (a_{m+1} - a_m) . p
                      {})  # the decision sets' data (_decision_data)
            if windows is not None:
                if len(windows) > WINDOWS_KEPT:
                    windows.clear()
                windows[key] = window
        self._window = window
        self._sample = (horizon.w0, z0, stance, half_box, horizon.box_gain)
        self._decision, self._kin_boxes = decision, kin_boxes

    def _decision_data(self, dec: np.ndarray) -> tuple:
        """What an evaluation needs of one decision set, formed once: the decision footsteps'
        columns of ``a_lo`` and of the increments (0 outside the window's columns; per footstep,
        one entry per ramp), their entries of ``p``, and the later footsteps' kinematic bounds."""
        key = tuple(dec.tolist())
        c0, c1, _, _, first_l, steps_l, _, _, per_decision = self._window
        hit = per_decision.get(key)
        if hit is None:
            width = c1 - c0
            cols = [j - c0 for j in key]
            first = [first_l[c] if 0 <= c < width else 0.0 for c in cols]
            # per decision footstep, its column of the increments (one entry per ramp)
            columns = [[row[c] if 0 <= c < width else 0.0 for row in steps_l] for c in cols]
            lo, hi = self._kin_boxes(len(key))
            lo_l, hi_l = lo[:, 1:].tolist(), hi[:, 1:].tolist()
            hit = per_decision[key] = (len(key), first, columns, self._p[:, list(key)].tolist(),
                                       [(lo_l[a], hi_l[a]) for a in (0, 1)])
        return hit

    def at(self, t_plan: float, held_shift: float = 0.0) -> Pair:
        """Both axes' :class:`AxisFeasibility` at plan time ``t_plan`` [s] (the same values as
        :meth:`AxisFeasibility.from_dcm_row` of :meth:`Horizon.dcm_row`, up to rounding);
        ``held_shift``: how much later than planned the held ramp starts [s] (``Horizon.dcm_row``'s
        ``held``).

        Each ramp's ``coef_m(t_plan)`` (see the module docstring) in closed form: the samples
        before the ramp starts weigh 0, those after it ends ``w_i``, those on it ``w_i (t + o_i -
        s) / D``, summed with the prefix sums of ``w_i`` and ``w_i o_i`` (``o_i = i delta``); the
        tail's integral as in :func:`~ismpc_core.stability.exp_ramp_integrals`; the clips as the
        comparisons ``min``/``max`` make. Then the ``coef_m`` go into the decision footsteps'
        coefficients of x_u (the same on both axes: ``row[decision]``) and into ``row . p`` per
        axis, each sum over the ramps in their order."""
        offsets, W, WO, W_all, tail, S, (eta, Tc, Tp, hold, e_Tp), _, _ = self._const
        _, _, starts, durations, _, _, first_p, steps_p, _ = self._window
        k, right, left, exp, held = 1.0 / eta, bisect.bisect_right, bisect.bisect_left, math.exp, self._held
        F, first, columns, p_dec, boxes = self._decision_data(self._decision(t_plan))
        coef = []
        for m, (s, D) in enumerate(zip(starts, durations)):
            if m == held:
                s = s + held_shift  # started (planned) earlier, held back by what the plan clock runs ahead
            r = s - t_plan  # the ramp's start, relative to t_plan [s]
            j0 = right(offsets, r)  # samples j < j0 have not reached the ramp
            j1 = left(offsets, r + D)  # samples j >= j1 are past it
            if j0 > j1:
                j1 = j0
            c = (-r * (W[j1] - W[j0]) + (WO[j1] - WO[j0])) / D + (W_all - W[j1])
            if tail:
                # min(max(x, Tc), Tp) as min and max choose: max(a, b) = b if b > a else a, min alike
                lo, hi = (Tc if Tc > r else r), r + D
                hi = Tc if Tc > hi else hi
                lo, hi = (Tp if Tp < lo else lo), (Tp if Tp < hi else hi)
                e_lo, e_hi = exp(-eta * lo), exp(-eta * hi)
                c += (e_lo * ((lo - r) + k) - e_hi * ((hi - r) + k)) / D + (e_hi - e_Tp)
                f = (Tp - r) / D
                f = 0.0 if 0.0 > f else f
                c += hold * (1.0 if 1.0 < f else f)
            coef.append(c)
        # each sum over the ramps in their order, as one pass over them would add
        cf = []
        for f, col in zip(first, columns):
            v = S * f
            for c, x in zip(coef, col):
                v += c * x
            cf.append(v)
        row_x, row_y = S * first_p[0], S * first_p[1]
        for c, (px, py) in zip(coef, steps_p):
            row_x += c * px
            row_y += c * py
        w0, z0, stance, half, gain = self._sample
        # AxisFeasibility._of in Python floats (2-5 decision footsteps: cheaper than arrays); the
        # footsteps' sum and the displacements' coefficients (the reverse cumulative sum) serve both axes
        total = 0
        for x in cf:
            total += x
        cd = list(cf)
        for j in range(F - 2, -1, -1):
            cd[j] += cd[j + 1]
        out = []
        for a, row_p in ((0, row_x), (1, row_y)):
            # x_u's part from the current ZMP and the fixed footsteps: row . p without the decision ones
            fixed = 0
            for c, v in zip(cf, p_dec[a]):
                fixed += c * v
            const = w0 * z0[a] + row_p - fixed
            spread = half[a] * gain
            if not F:
                out.append(AxisFeasibility(const - spread, const + spread, 0.0, gain))
                continue
            const += total * stance[a]
            lo = hi = 0.0
            for cj, kl, kh in zip(cd[1:], boxes[a][0], boxes[a][1]):
                x0, x1 = cj * kl, cj * kh
                lo += x1 if x1 < x0 else x0  # min(x0, x1), as it chooses
                hi += x1 if x1 > x0 else x0  # max(x0, x1)
            out.append(AxisFeasibility(const - spread + lo, const + spread + hi, cd[0], gain))
        return out[0], out[1]
