"""The step-timing adaptation's side of the gait generator (:class:`ismpc_core.controller.ISMPC`).

:mod:`ismpc_core.timing` has the rule and the closed form; this mixin builds the exact model it is
checked against (the controller's horizon model read at a shifted plan clock, the sub-regions cut
to the swing's reach along its route) and applies a chosen shortening to the controller's state.
It reads the controller's plan, parameters, state and horizon model; docs/timing.md has the
derivation.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Sequence

from .decomposition import Obstacle
from .feasibility import AxisFeasibility, feasibility_region
from .iteration import Iteration
from .regions import ConvexRegion
from .swing import H_START, SPEED_CAP_FACTOR, crossing_route, route_offset, route_time
from .timing_model import ShiftedFeasibility
from .timing import Candidate, Exact, Reach, TimingProblem, retimed_swing_clock, shortest_time_left

if TYPE_CHECKING:  # the attributes this mixin reads, for type checkers
    from .axis_model import Horizon
    from .iteration import ControllerState
    from .params import ISMPCParams
    from .plan import FootstepPlan


def adapted_route(crossing_swing: str) -> str:
    """The crossing route of a shortened step: it has no time for the "around" detour, so the
    shortest route around the stance sole, "tangent"; the other routes stay as they are."""
    return "tangent" if crossing_swing == "around" else crossing_swing


class StepTimingSearch:
    """Mixin of :class:`~ismpc_core.controller.ISMPC`: the timing search and the shortening."""

    params: "ISMPCParams"
    plan: "FootstepPlan"
    state: "ControllerState"
    _horizon: "Horizon"

    def timing_problem(self, it: Iteration, obstacles: Sequence[Obstacle]) -> TimingProblem | None:
        """The step-timing search of ``it`` (:mod:`ismpc_core.timing`), or None after the plan; its
        ``solve()`` is what :meth:`step` uses when no sub-region is feasible. In double support the
        decision is the coming single support's duration (:meth:`_double_support_problem`)."""
        if it.n >= self.plan.n_steps or not len(it.decision):
            return None
        if it.phase == "double":
            return self._double_support_problem(it, obstacles)
        pr, st, s = self.params, self.state, self.plan.steps[it.n]
        left = s.t_end - it.t_k
        ss_elapsed = (it.t_k - s.t_ss_start) - (st.clock_shift - st.step_shift)  # on the real clock
        shortest = shortest_time_left(left, ss_elapsed, pr.min_single_support, pr.sampling_time)
        regions = self._first_step_regions(it.stance, it.stance_foot, obstacles)
        elapsed, duration = self._swing_clock(it.n, it.t_k)
        phase = elapsed / duration
        u = (float(it.dcm[0]), float(it.dcm[1]))
        axes: dict[float, tuple[AxisFeasibility, AxisFeasibility]] = {0.0: it.axis_feasibility}
        model: list[ShiftedFeasibility] = []  # the exact model at other timings, formed when first needed

        def axes_at(d: float) -> tuple[AxisFeasibility, AxisFeasibility]:
            if d not in axes:
                if not model:
                    model.append(self._shifted_feasibility(it, left - shortest))
                axes[d] = model[0].at(self.time + (st.clock_shift + d))
            return axes[d]

        def exact(index: int, d: float) -> Exact:
            cut = regions[index].clipped(
                *self._reach(it.n, it.stance, retimed_swing_clock(phase, left - d), regions[index]),
                min_size=pr.min_region_size)
            if cut is None:
                return Exact(None, regions[index].bounds, axes_at(d))
            return Exact(feasibility_region(*axes_at(d), cut).margin(u), cut.bounds, axes_at(d))

        return TimingProblem([(r.priority, r.bounds) for r in regions],
                             lambda i: self._timing_candidate(it, regions[i], phase), u, pr.eta, left, shortest,
                             it.axis_feasibility, exact, axes_at, pr.min_region_size, pr.timing_margin)

    def _double_support_problem(self, it: Iteration, obstacles: Sequence[Obstacle]) -> TimingProblem:
        """The search in the double support of step ``n``: the touch-down ``t_s`` that ends the
        coming single support comes earlier (``T_ds`` unchanged: the running ramp keeps its
        timing, the later ones move, ``Horizon.at(..., held)``). With ``lambda = exp(-eta (t_s -
        t_k))`` the F^k bounds are affine in lambda as in single support (docs/timing.md, "Double
        support"), so the same search runs: the same closed form and exact checks, with the
        sub-regions uncut (the swing has not started: no reach cut, as in the paper's rule) and
        each one's route bound on the whole shortened single support (``1 - H_START`` of it moves
        horizontally)."""
        pr, st, s = self.params, self.state, self.plan.steps[it.n]
        base = st.ds_shift  # a shortening decided earlier in this double support
        left = s.t_end - (it.t_k + base)
        to_ss = s.t_ss_start - it.t_k  # what is left of the double support [s]
        shortest = shortest_time_left(left, -to_ss, pr.min_single_support, pr.sampling_time)
        regions = self._first_step_regions(it.stance, it.stance_foot, obstacles)
        u = (float(it.dcm[0]), float(it.dcm[1]))
        axes: dict[float, tuple[AxisFeasibility, AxisFeasibility]] = {0.0: it.axis_feasibility}
        model: list[ShiftedFeasibility] = []
        t_now = self.time + st.clock_shift

        def axes_at(d: float) -> tuple[AxisFeasibility, AxisFeasibility]:
            if d not in axes:
                if not model:
                    model.append(self._shifted_feasibility(it, base + (left - shortest), held=it.n))
                total = base + d
                axes[d] = model[0].at(t_now + total, total)
            return axes[d]

        def exact(index: int, d: float) -> Exact:
            return Exact(feasibility_region(*axes_at(d), regions[index]).margin(u), regions[index].bounds, axes_at(d))

        def candidate(index: int) -> Candidate:
            r = regions[index]
            return Candidate(r.priority, r.bounds, to_ss + self._route_time(it, r) / (1.0 - H_START), None)

        return TimingProblem([(r.priority, r.bounds) for r in regions], candidate, u, pr.eta, left, shortest,
                             it.axis_feasibility, exact, axes_at, pr.min_region_size, pr.timing_margin)

    def _route_time(self, it: Iteration, region: ConvexRegion,
                    points: tuple[tuple[float, float], tuple[float, float]] | None = None) -> float:
        """Horizontal time [s] the swing foot needs to the nearest point of ``region`` along the
        adapted route (:func:`ismpc_core.swing.route_time`); ``points``: the swing foot's and the
        stance foot's (x, y) [m], if the caller has them."""
        pr, s = self.params, self.plan.steps[it.n]
        if points is None:
            f = self.state.feet_pos[s.swing_foot]
            points = (float(f[0]), float(f[1])), (float(it.stance[0]), float(it.stance[1]))
        foot, stance = points
        x0, x1, y0, y1 = region.bounds
        near = (min(max(foot[0] - stance[0], x0), x1), min(max(foot[1] - stance[1], y0), y1))
        side = 1.0 if s.swing_foot == "left" else -1.0
        return route_time(foot, (stance[0] + near[0], stance[1] + near[1]), stance, side, pr.foot_length,
                          pr.foot_width, adapted_route(pr.crossing_swing), pr.swing_max_speed,
                          self.state.feet_vel[s.swing_foot], pr.swing_max_accel,
                          SPEED_CAP_FACTOR * pr.swing_max_speed / math.sqrt(2.0))

    def _timing_search(self, it: Iteration, obstacles: Sequence[Obstacle]) -> float | None:
        """How much earlier the running step should touch down [s] (rule 2 of
        :mod:`ismpc_core.timing`), or None. Called in single support when no sub-region is
        feasible at the planned timing (in double support: how much shorter the coming single
        support should be)."""
        problem = self.timing_problem(it, obstacles)
        choice = problem.solve() if problem is not None else None
        return None if choice is None else choice.delta_t

    def _shifted_feasibility(self, it: Iteration, max_shortening: float, held: int | None = None) -> ShiftedFeasibility:
        """The exact F^k data of ``it``'s state at the plan times of every shortening in ``[0,
        max_shortening]`` [s] (:mod:`ismpc_core.timing_model`): the values of
        :meth:`_axis_feasibility_at`, with what does not depend on the timing formed once
        (``held``: the double-support ramp that keeps its timing)."""
        pr, st = self.params, self.state
        t0 = self.time + st.clock_shift
        return ShiftedFeasibility(
            self._horizon, t0, t0 + max(max_shortening, 0.0), st.landed, (float(it.zmp[0]), float(it.zmp[1])),
            (float(it.stance[0]), float(it.stance[1])), (pr.footprint_x / 2, pr.footprint_y / 2),
            lambda t: self._decision(it.n, t), lambda F: self._kin_boxes(it.n, F), held,
            self.__dict__.setdefault("_timing_windows", {}))  # (a derived cache: see ShiftedFeasibility)

    def _axis_feasibility_at(self, it: Iteration, t_plan: float,
                             held: tuple[int, float] | None = None) -> tuple[AxisFeasibility, AxisFeasibility]:
        """Both axes' F^k data of ``it``'s state at plan time ``t_plan`` [s] (what
        :meth:`_models_at` then :meth:`AxisFeasibility.from_model` give, without the QP's matrices)."""
        pr, h = self.params, self._horizon
        decision = self._decision(it.n, t_plan)
        lo, hi = self._kin_boxes(it.n, len(decision))
        row = h.dcm_row(t_plan) if held is None else h.dcm_row(t_plan, held)
        return tuple(
            AxisFeasibility.from_dcm_row(row, h.w0, float(it.zmp[a]), self.state.landed[a], decision,
                                         float(it.stance[a]), lo[a], hi[a],
                                         (pr.footprint_x if a == 0 else pr.footprint_y) / 2, h.box_gain)
            for a in (0, 1)
        )

    def _timing_candidate(self, it: Iteration, region: ConvexRegion, phase: float) -> Candidate:
        """``region`` for the timing search: the time its nearest point needs to be reached along
        the adapted swing's route (:func:`ismpc_core.swing.route_time`), as time left to touch-down
        (the re-timed swing moves horizontally for ``1 - max(phase, H_START)`` of the remaining
        ``1 - phase`` of its clock), and the swing's reach box as a function of the time left (what
        :meth:`_reach` gives on the re-timed clock). (Positions as Python floats: the same
        arithmetic as on arrays, without their overhead.)"""
        pr, s = self.params, self.plan.steps[it.n]
        f = self.state.feet_pos[s.swing_foot]
        foot, stance = (float(f[0]), float(f[1])), (float(it.stance[0]), float(it.stance[1]))
        x0, x1, y0, y1 = region.bounds
        side = 1.0 if s.swing_foot == "left" else -1.0
        route = adapted_route(pr.crossing_swing)
        t_route = self._route_time(it, region, (foot, stance))
        moving = (1.0 - max(phase, H_START)) / max(1.0 - phase, 1e-9)  # horizontal share of the time left
        centre, offset = (foot[0] - stance[0], foot[1] - stance[1]), 0.0
        if route == "tangent":
            mid = (stance[0] + 0.5 * (x0 + x1), stance[1] + 0.5 * (y0 + y1))
            corners = crossing_route(foot, mid, stance, side, pr.foot_length, pr.foot_width)
            if corners:  # the route must pass the stance sole's corners
                c = corners[-1]
                centre = (c[0] - stance[0], c[1] - stance[1])
                offset = route_offset(foot, corners)
        reach = Reach(centre, pr.swing_max_speed * moving, offset, 0.5 * pr.min_region_size + 1e-9)
        return Candidate(region.priority, region.bounds, t_route / max(moving, 1e-9), reach)

    def _shorten(self, it: Iteration, d: float) -> None:
        """Bring the running step's touch-down ``d`` seconds forward: the plan's clock runs ``d``
        further ahead (later steps keep their durations), and the swing is re-timed from its
        current phase so that it lands at the new touch-down."""
        st, s = self.state, self.plan.steps[it.n]
        if it.phase == "double":  # the coming single support: the later ramps move, the running one stays
            st.ds_shift = st.ds_shift + d
            st.swing_clock = (it.n, s.T_ss - st.ds_shift, -st.ds_shift)  # (read on the clock that folds it in)
            st.adapted_step = it.n
            return
        elapsed, duration = self._swing_clock(it.n, it.t_k)
        st.clock_shift = st.clock_shift + d
        t_new = self.time + st.clock_shift
        e, T = retimed_swing_clock(elapsed / duration, s.t_end - t_new)
        st.swing_clock = (it.n, T, e - (t_new - s.t_ss_start))
        st.adapted_step = it.n
