"""The gait generator: one IS-MPC iteration per ``step`` call (paper Fig. 2).

Per call at ``t_k = k delta``:

1. measured CoM position/velocity and ZMP -> DCM ``(x_u, y_u)``;
2. per-axis linear model of the horizon (:mod:`ismpc_core.axis_model`);
3. first-footstep sub-regions: ``standard`` mode uses K-bar only (the paper's
   baseline); ``nonconvex`` mode decomposes the non-convex KAR (crossing
   regions, obstacles) (:mod:`ismpc_core.decomposition`);
4. feasibility check and selection with the closed-form ``F^k(K_nu)``
   (:mod:`ismpc_core.feasibility`, :mod:`ismpc_core.selection`);
5. the QP (6) with the selected sub-region (:mod:`ismpc_core.qp`). If no
   sub-region is feasible, or the solver rejects the QP, ``status`` is
   ``"infeasible"`` and a fallback QP is solved with the least infeasible
   sub-region: first the *sole* QP (``fallback_use_sole``): the stability
   constraint stays hard and the ZMP box may grow by ``e`` (exact linear
   penalty) up to the sole's edges (:attr:`ISMPC.sole_margin`): a DCM up to
   about ``e`` outside ``F^k`` is caught with the whole sole, as a robot
   would; if that is not enough, the *relaxed* QP (box grown to the sole,
   stability constraint softened by a heavily weighted slack). The
   references stay finite; ``fallback`` and ``zmp_box_growth`` say which QP
   gave them and how far the ZMP may leave the ``d_z`` box;
6. references: CoM by integrating the LIP one sample from the measured state
   with the first ZMP velocity; feet from the swing trajectory
   (:mod:`ismpc_core.swing`).

All mutable data lives in :class:`ControllerState` (``get_state``/``set_state``).
"""

from __future__ import annotations

import copy
import math
import time
from typing import Literal, Mapping, Sequence

import numpy as np

from .axis_model import AxisModel, DecisionColumns, Horizon
from .zmp_constraint import Held
from .decomposition import Obstacle, canonical_to_support_frame, decompose_for_support, kbar
from .feasibility import AxisFeasibility, box_growth_needed, feasibility_region
from .lip import discrete_lip
from .params import ISMPCParams
from .plan import FootstepPlan, other_foot
from .qp import AxisQPBuilder, QPSolution, solve_qp
from .regions import ConvexRegion
from .selection import select_region
from .reach import SwingReach
from .swing import SPEED_CAP_FACTOR, SwingPlan, swing_step
from .timing_search import StepTimingSearch, adapted_route
from .iteration import ControllerState, Iteration, MPCOutput  # noqa: F401  (re-exported)

Mode = Literal["standard", "nonconvex"]

#: extra ZMP-box growth of the sole fallback beyond the closed-form minimum, so that the
#: fallback plan does not start exactly on the boundary of the grown F^k [m]
SOLE_GROWTH_MARGIN = 1.0e-3



class ISMPC(SwingReach, StepTimingSearch):
    """Non-convex IS-MPC gait generator.

    Parameters
    ----------
    params: the IS-MPC settings.
    plan: candidate footsteps and timing.
    mode: ``"nonconvex"`` (crossing regions and obstacle decomposition) or
        ``"standard"`` (K-bar only, the paper's baseline).
    solver: ``"daqp"`` (default, called directly) or any qpsolvers backend name.
    crossing: in ``nonconvex`` mode, include the crossing regions K2, K3.
    """

    def __init__(
        self,
        params: ISMPCParams,
        plan: FootstepPlan,
        mode: Mode = "nonconvex",
        solver: str = "daqp",
        crossing: bool = True,
        warm_start: bool = True,
    ) -> None:
        if mode not in ("standard", "nonconvex"):
            raise ValueError(f"mode: must be 'standard' or 'nonconvex', got {mode!r}")
        if any(abs(s.yaw) > 1e-12 for s in plan.steps):
            raise ValueError(
                "plan: footstep orientations must all be 0 rad (a common non-zero or "
                "varying orientation is not supported yet)"
            )
        self.params = params
        self.plan = plan
        self.mode = mode
        self.solver = solver
        self.crossing = crossing and mode == "nonconvex"
        self.warm_start = warm_start
        self._A, self._B = discrete_lip(params.eta, params.sampling_time)
        self._qp = AxisQPBuilder(params.C, params.sampling_time, params.footstep_weight, params.fallback_slack_weight,
                                 params.zmp_centering_weight)
        self._cand = np.vstack([plan.candidate_vector(0), plan.candidate_vector(1)])
        self._horizon = Horizon(params, plan.anchor_rows, plan.ramp_starts, plan.ramp_durations)
        self._step_ends = [s.t_end for s in plan.steps]  # [s]
        self._kin_cache: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        self._regions_key: tuple | None = None
        self._regions: list[ConvexRegion] = []
        self.state = self.initial_state()

    # -- state -------------------------------------------------------------
    def initial_state(self) -> ControllerState:
        lf, rf = self.plan.left_foot, self.plan.right_foot
        return ControllerState(
            k=0,
            landed=self._cand.copy(),
            feet_pos={"left": np.array([lf[0], lf[1], 0.0]), "right": np.array([rf[0], rf[1], 0.0])},
            feet_vel={"left": np.zeros(3), "right": np.zeros(3)},
            zmp=np.array([(lf[0] + rf[0]) / 2, (lf[1] + rf[1]) / 2]),
        )

    def get_state(self) -> ControllerState:
        return copy.deepcopy(self.state)

    def set_state(self, state: ControllerState) -> None:
        self.state = copy.deepcopy(state)

    @property
    def time(self) -> float:
        return self.state.k * self.params.sampling_time

    def replay_at(
        self,
        k: int,
        landed: np.ndarray,
        feet_pos: Mapping[str, Sequence[float]] | None = None,
        clock_shift: float = 0.0,
        adapted_step: int = -1,
        feet_vel: Mapping[str, Sequence[float]] | None = None,
    ) -> None:
        """Put the controller at sample ``k`` as a logged run had it, so that :meth:`prepare`
        rebuilds that sample's iteration (decomposition, F^k, selection) from the logged
        measurements: the footstep vectors ``landed`` (2, n_p) [m] (candidates, the landed ones
        replaced), the feet references ``{"left": (3,), "right": (3,)}`` at ``t_k`` [m] (None:
        the initial feet), the plan clock's lead ``clock_shift`` [s] and the step last shortened by
        the timing adaptation (0-based; -1: none), and the feet velocity references at ``t_k``
        [m/s] (None: at rest; the reach box of a limited swing, ``swing_max_accel``, depends on
        them). Everything else starts afresh (no warm start, no swing memory): a replay of the
        selection, not of the QP's iterates."""
        st = self.initial_state()
        landed = np.asarray(landed, dtype=float)
        if landed.shape != st.landed.shape:
            raise ValueError(f"landed: expected shape {st.landed.shape} (x, y rows of the plan's footsteps), "
                             f"got {landed.shape}")
        st.k, st.landed, st.clock_shift = int(k), landed.copy(), float(clock_shift)
        st.adapted_step = st.timing_step = int(adapted_step)
        for foot, pos in (feet_pos or {}).items():
            st.feet_pos[foot] = np.array(pos, dtype=float)
        for foot, vel in (feet_vel or {}).items():
            st.feet_vel[foot] = np.array(vel, dtype=float)
        self.state = st

    # -- helpers -----------------------------------------------------------
    def _decision(self, n: int, t_k: float) -> np.ndarray:
        """Indices into p of the decision footsteps: targets touching down within T_p (the steps
        end in order, so they are the consecutive steps n, n+1, ... that do)."""
        Tp = self.params.preview_horizon
        ends = self._step_ends
        m = n
        while m < len(ends) and ends[m] - t_k < Tp - 1e-9:
            m += 1
        return np.arange(2 + n, 2 + m)

    def _kin_boxes(self, n: int, F: int) -> tuple[np.ndarray, np.ndarray]:
        """K-bar bounds of f_j - f_{j-1} for j = 2..F (entry 0 is the first-footstep region).

        They depend on (n, F) only: computed once each (read-only arrays)."""
        key = (n, F)
        boxes = self._kin_cache.get(key)
        if boxes is None:
            pr = self.params
            lo, hi = np.zeros((2, F)), np.zeros((2, F))
            for j in range(1, F):
                side = 1.0 if self.plan.steps[n + j].swing_foot == "left" else -1.0
                lo[0, j], hi[0, j] = -pr.kar_x / 2, pr.kar_x / 2
                c = side * pr.lateral_displacement
                lo[1, j], hi[1, j] = c - pr.kar_y / 2, c + pr.kar_y / 2
            lo.setflags(write=False)
            hi.setflags(write=False)
            boxes = self._kin_cache[key] = (lo, hi)
        return boxes

    def _first_step_regions(
        self, stance: np.ndarray, stance_foot: str, obstacles: Sequence[Obstacle]
    ) -> list[ConvexRegion]:
        """Sub-regions of ``f^1 - f^0`` (support frame): K-bar alone, or the decomposed KAR."""
        key = (float(stance[0]), float(stance[1]), stance_foot, tuple(obstacles))
        if key == self._regions_key:  # a derived cache: the same inputs give the same regions
            return self._regions
        if self.mode == "standard":
            regions = canonical_to_support_frame([kbar(self.params)], stance_foot)
        else:
            regions = decompose_for_support(
                self.params, obstacles, key[:2], 0.0, stance_foot, crossing=self.crossing,
                crossing_center_y=self.params.crossing_offset_y,
            )
        self._regions_key, self._regions = key, regions
        return regions

    def _models_at(
        self, n: int, t_plan: float, stance: np.ndarray, z: np.ndarray, held: Held = None
    ) -> tuple[np.ndarray, tuple[AxisModel, AxisModel]]:
        """The decision footsteps and both axes' models (steps 2-3) at plan time ``t_plan`` [s]
        (``held``: the running double support held back, see :meth:`plan_clock`)."""
        pr, st = self.params, self.state
        decision = self._decision(n, t_plan) if n < self.plan.n_steps else np.zeros(0, dtype=int)
        lo, hi = self._kin_boxes(n, len(decision))
        timing = self._horizon.at(t_plan) if held is None else self._horizon.at(t_plan, held)
        # the decision footsteps are p's entries 2+n .. 2+n+F-1 (_decision): sliced, not indexed by the
        # array (numpy's fancy indexing costs ~1 us a call); both axes' fixed footsteps and candidates in
        # one copy each (their rows contiguous, the same values as before)
        span = slice(2 + n, 2 + n + len(decision))
        columns = DecisionColumns.of(timing, decision, span)
        fixed, cand = st.landed.copy(), self._cand[:, span].copy()
        fixed[:, span] = 0.0
        models = tuple(
            AxisModel.build(
                pr, timing, st.landed[a], cand[a], decision, stance[a], lo[a], hi[a], z[a],
                (pr.footprint_x if a == 0 else pr.footprint_y) / 2, columns, fixed[a],
            )
            for a in (0, 1)
        )
        return decision, models

    def _solve(
        self, mx: AxisModel, my: AxisModel, u: np.ndarray, region: ConvexRegion | None, relaxed: bool,
        growth: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[np.ndarray | None, np.ndarray | None, QPSolution]:
        """Solve x and y (decoupled, or coupled for a polygonal region); returns (vx, vy, worst).

        ``growth``: ZMP-box growth per axis [m] (the fallbacks).

        Warm start: the previous solution of the same QP, shifted by one sample
        (:meth:`_shift_warm`). Its ZMP samples lie on the bounds the ZMP box has at the same
        instants now, so daqp recovers the working set from it. The sole QP's growth is
        recomputed from the DCM at every sample, which moves all its box bounds: there the
        previous working set is passed on as such (its multipliers, shifted alike); with about
        one active constraint per ZMP sample that saves some hundred daqp iterations."""
        st = self.state
        key = "relaxed" if relaxed else ("sole" if max(growth) > 0.0 else "nominal")
        use_dual = key == "sole"
        if region is None or region.is_box:
            rb = None if region is None else region.bounds
            bx, by = (None, None) if rb is None else ((rb[0], rb[1]), (rb[2], rb[3]))
            out, sols, A = [], [], None
            # the y QP shares the x QP's A (the same decision columns and stability row: see build)
            same = mx.Md is my.Md and mx.tD is my.tD and mx.g is my.g and (bx is None) == (by is None)
            for axis, (m, b) in enumerate(((mx, bx), (my, by))):
                prob = self._qp.build(m, float(u[axis]), b if m.F else None, relaxed, growth[axis], A)
                A = prob.A if same else None
                name = f"{key}{axis}"
                warm = st.warm.get(name) if self.warm_start else None
                if warm is not None and len(warm) != len(prob.q):
                    warm = None
                dual = st.warm_dual.get(name) if self.warm_start and use_dual else None
                if dual is not None and len(dual) != len(prob.lb):
                    dual = None
                sol = solve_qp(prob, self.solver, warm, dual_start=dual)
                sols.append(sol)
                out.append(sol.v)
                st.warm[name] = sol.v
                if use_dual:
                    st.warm_dual[name] = sol.dual
            worst = sols[0] if not sols[0].ok else sols[1]
            worst = QPSolution(worst.v, worst.status, worst.solver, sols[0].solve_time_s + sols[1].solve_time_s,
                               worst.exitflag, parts=tuple(sols))
            if not all(s.ok for s in sols):
                return None, None, worst
            return out[0], out[1], worst
        prob, nx = self._qp.build_coupled(mx, my, u, region, relaxed, growth)
        sol = solve_qp(prob, self.solver, None)
        if not sol.ok:
            return None, None, sol
        return sol.v[:nx], sol.v[nx:], sol

    def _shift_warm(self, key: tuple) -> None:
        """Shift the stored solutions and multipliers by one sample (warm start of the next QP);
        drop them when the running step or the number of decision footsteps (``key``) changed.

        Solutions: ZMP velocities 1..C-1 move to 0..C-2 (the last is repeated). Multipliers: the
        ZMP-box rows 2..C (rows of A: stability, C box rows, kinematic rows) move to 1..C-1."""
        st = self.state
        same = key == st.warm_key
        C = self.params.C
        for store, first in ((st.warm, 0), (st.warm_dual, 1)):
            for name, v in list(store.items()):
                if v is None:
                    continue
                if not same:
                    store[name] = None
                    continue
                w = v.copy()
                w[first : first + C - 1] = v[first + 1 : first + C]
                store[name] = w
        st.warm_key = key

    def plan_clock(self) -> tuple[float, int, str, Held]:
        """``(t_k, n, phase, held)`` now: the plan's clock ``k delta + clock_shift`` [s], the
        running step and phase there, and the double-support ramp held back by a shortening
        decided in that double support (``ControllerState.ds_shift``; None otherwise). Once that
        single support has begun the shortening is a clock shift like any other (the ramp is
        complete): :meth:`step` folds it into ``clock_shift``, and this reads it so until then."""
        st, plan = self.state, self.plan
        t_k = self.time + st.clock_shift
        n, phase = plan.step_index_at(t_k), plan.phase_at(t_k)
        if not st.ds_shift:
            return t_k, n, phase, None
        if phase == "double":
            return t_k, n, phase, (n, st.ds_shift)
        t_k += st.ds_shift
        return t_k, plan.step_index_at(t_k), plan.phase_at(t_k), None

    # -- the iteration -----------------------------------------------------
    def prepare(
        self,
        com_pos: Sequence[float],
        com_vel: Sequence[float],
        zmp: Sequence[float] | None = None,
        obstacles: Sequence[Obstacle] = (),
    ) -> Iteration:
        """Steps 1-4 of the iteration at the current time, without changing the state."""
        pr, plan, st = self.params, self.plan, self.state
        c, cv = np.asarray(com_pos, dtype=float).reshape(-1), np.asarray(com_vel, dtype=float).reshape(-1)
        if c.shape != (3,) or cv.shape != (3,):
            raise ValueError("com_pos and com_vel: expected 3 numbers each [m], [m/s]")
        z = st.zmp.copy() if zmp is None else np.asarray(zmp, dtype=float).reshape(-1)
        if z.shape != (2,):
            raise ValueError("zmp: expected 2 numbers (x, y) [m] or None")
        # fast path: a NaN or inf makes the sum non-finite (on Python floats: 3 ufunc calls cost more)
        cl, cvl = c.tolist(), cv.tolist()
        if not math.isfinite(sum(cl) + sum(cvl) + sum(z.tolist())):
            for name, v in (("com_pos", c), ("com_vel", cv), ("zmp", z)):
                if not all(math.isfinite(x) for x in v.tolist()):
                    raise ValueError(f"{name}: must be finite, got {v.tolist()}")
        t_k, n, phase, held = self.plan_clock()
        N = plan.n_steps
        if n < N:
            stance_foot = plan.steps[n].stance_foot
            stance_idx = plan.stance_index[n]
        else:
            stance_foot = plan.support_foot_at(t_k)
            stance_idx = plan.final_index[stance_foot]
        stance = st.landed[:, stance_idx].copy()
        if held is None:
            decision, models = self._models_at(n, t_k, stance, z)
        else:  # the model sees the later ramps ``held[1]`` earlier (the plan read that far ahead)
            decision, models = self._models_at(n, t_k + held[1], stance, z, held)
        F = len(decision)
        eta = pr.eta  # the DCM x_c + xdot_c / eta (lip.dcm) on floats: numpy's element-wise operations
        uf = (cl[0] + cvl[0] / eta, cl[1] + cvl[1] / eta)
        u = np.array(uf)
        fx, fy = AxisFeasibility.from_model(models[0]), AxisFeasibility.from_model(models[1])
        # timed: decomposition + feasibility check + selection (the reach cut belongs to the
        # kinematic constraint of both modes)
        t0 = time.perf_counter()
        if F:
            regions = self._first_step_regions(stance, stance_foot, obstacles)
            t1 = time.perf_counter()
            if phase == "single":
                regions = self._reachable(regions, n, t_k, stance)
            t2 = time.perf_counter()
            feas = [feasibility_region(fx, fy, r) for r in regions]
            sel = select_region([r.priority for r in regions], [f.margin(uf) for f in feas]) if regions else None
            t_selection = (t1 - t0) + (time.perf_counter() - t2)
        else:
            regions, feas, sel, t_selection = [], [], None, 0.0
        return Iteration(t_k, n, phase, stance_foot, stance, decision, models, c, cv, z, u,
                         (fx, fy), regions, feas, sel, t_selection, held)

    def solve(self, it: Iteration, region_index: int | None, relaxed: bool = False,
              growth: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray | None, np.ndarray | None, QPSolution]:
        """The QP (6) of ``it`` with sub-region ``region_index`` for the first footstep;
        ``relaxed`` / ``growth``: stability slack / ZMP-box growth [m] of the fallbacks."""
        region = it.regions[region_index] if region_index is not None else None
        return self._solve(it.models[0], it.models[1], it.dcm, region, relaxed, growth)

    def sole_growth(self, it: Iteration, region_index: int | None) -> np.ndarray | None:
        """ZMP-box growth [m] with which the DCM is in F^k of sub-region ``region_index``
        (closed form, :func:`~ismpc_core.feasibility.box_growth_needed`, plus
        ``SOLE_GROWTH_MARGIN``); None if the sole is not wide enough."""
        room = np.array(self.sole_margin)
        if not np.all(room > 0.0):
            return None
        fk = it.fk(region_index)
        need = box_growth_needed(fk, *it.axis_feasibility, it.dcm, tuple(room))
        if np.any(need > room):
            return None
        return np.minimum(np.where(need > 0.0, need + SOLE_GROWTH_MARGIN, 0.0), room)

    @property
    def sole_margin(self) -> tuple[float, float]:
        """How far the fallback may move the ZMP beyond the d_z box, per axis [m]:
        up to the sole's edges, ``(foot_length - d_z,x) / 2`` and ``(foot_width - d_z,y) / 2``
        (0 with ``fallback_use_sole=False``)."""
        p = self.params
        if not p.fallback_use_sole:
            return (0.0, 0.0)
        return (max(0.0, 0.5 * (p.foot_length - p.footprint_x)), max(0.0, 0.5 * (p.foot_width - p.footprint_y)))

    def step(
        self,
        com_pos: Sequence[float],
        com_vel: Sequence[float],
        zmp: Sequence[float] | None = None,
        obstacles: Sequence[Obstacle] = (),
    ) -> MPCOutput:
        """One IS-MPC iteration from the measured state (see the module docstring)."""
        t_start = time.perf_counter()
        pr, st = self.params, self.state
        t_real = self.time
        if st.ds_shift and self.plan.phase_at(self.time + st.clock_shift) != "double":
            st.clock_shift, st.ds_shift = st.clock_shift + st.ds_shift, 0.0  # the shortened single support began
        it = self.prepare(com_pos, com_vel, zmp, obstacles)
        if it.n != st.timing_step:  # a new step: its single support starts on today's clock
            st.timing_step, st.step_shift = it.n, st.clock_shift
        if pr.timing_adaptation and it.selection is not None and not it.selection.feasible:
            shortening = self._timing_search(it, obstacles)
            if shortening is not None:
                self._shorten(it, shortening)
                it = self.prepare(com_pos, com_vel, zmp, obstacles)
        sel, F = it.selection, len(it.decision)
        used = sel.index if sel is not None else None
        if F and used is None:  # every sub-region is blocked: fall back to K-bar, relaxed
            it.regions = canonical_to_support_frame([kbar(pr)], it.stance_foot)
            it.region_feasibility = [feasibility_region(*it.axis_feasibility, it.regions[0])]
            used = 0
        feas_used = it.region_feasibility[used] if used is not None else feasibility_region(
            *it.axis_feasibility, None)
        self._shift_warm((it.n, F))
        status, fallback, growth = "optimal", "none", np.zeros(2)
        vx = vy = None
        if sel is None or sel.feasible:
            vx, vy, _ = self.solve(it, used)
        if vx is None:
            status = "infeasible"
            g = self.sole_growth(it, used)
            if g is not None:
                vx, vy, _ = self.solve(it, used, growth=tuple(g))
                fallback, growth = "sole", g
            if vx is None:
                growth = np.array(self.sole_margin)
                vx, vy, _ = self.solve(it, used, relaxed=True, growth=tuple(growth))
                fallback = "relaxed"
            if vx is None:
                status, fallback, growth = "failed", "none", np.zeros(2)
        C, d = pr.C, it.decision
        if vx is None:
            zd = np.zeros(2)
            steps_xy = np.column_stack([self._cand[0, d], self._cand[1, d]])
        else:
            zd = np.array([vx[0], vy[0]])
            steps_xy = np.empty((F, 2))
            steps_xy[:, 0], steps_xy[:, 1] = vx[C : C + F], vy[C : C + F]

        # CoM / ZMP references: LIP integrated one sample from the measured state. The 3x3 product
        # stays numpy's (BLAS rounds it its own way); ``+ B zdot`` and the acceleration eta^2 (x_c -
        # x_z) (lip.lip_acceleration) are numpy's element-wise operations in order, on floats
        c, cv, z = it.com_pos, it.com_vel, it.zmp
        Bd, zdf, ref = self._B.tolist(), zd.tolist(), []
        for a in (0, 1):
            x = (self._A @ np.array([c[a], cv[a], z[a]])).tolist()
            ref.append((x[0] + Bd[0] * zdf[a], x[1] + Bd[1] * zdf[a], x[2] + Bd[2] * zdf[a]))
        (cx, vcx, zx), (cy, vcy, zy) = ref
        com_ref, vel_ref, zmp_ref = np.array([cx, cy, pr.com_height]), np.array([vcx, vcy, 0.0]), np.array([zx, zy])
        e2 = pr.eta**2
        acc_ref = np.array([e2 * (cx - zx), e2 * (cy - zy), 0.0])
        mx, my = it.models
        centre = np.array([mx.m_known[0] + mx.Md[0] @ steps_xy[:, 0], my.m_known[0] + my.Md[0] @ steps_xy[:, 1]])

        self._update_feet(it.n, it.t_k, it.phase, it.stance, steps_xy)
        st.zmp = zmp_ref.copy()
        st.k += 1
        N, steps = self.plan.n_steps, self.plan.steps
        return MPCOutput(
            time=t_real,
            com_pos_ref=com_ref,
            com_vel_ref=vel_ref,
            com_acc_ref=acc_ref,
            zmp_ref=zmp_ref,
            zmp_vel_ref=zd,
            lfoot_pos_ref=st.feet_pos["left"].copy(),
            lfoot_vel_ref=st.feet_vel["left"].copy(),
            lfoot_yaw_ref=0.0,
            rfoot_pos_ref=st.feet_pos["right"].copy(),
            rfoot_vel_ref=st.feet_vel["right"].copy(),
            rfoot_yaw_ref=0.0,
            support_foot=it.stance_foot,
            phase=it.phase,
            step_index=min(it.n + 1, N),
            dcm=it.dcm,
            footsteps=steps_xy,
            status=status,
            solve_time_s=time.perf_counter() - t_start,
            selection_time_s=it.selection_time_s,
            support_regions=it.regions,
            stance=it.stance,
            region_feasibility=it.region_feasibility,
            selected_index=(sel.index if sel is not None and sel.feasible else None),
            used_index=used,
            feasible_count=sel.feasible_count if sel is not None else 0,
            feasibility=feas_used,
            margin=feas_used.margin(it.dcm),
            zmp_box_centre=centre,
            fallback=fallback,
            zmp_box_growth=growth,
            touchdown_time=(steps[min(it.n, N - 1)].t_end - st.clock_shift - st.ds_shift) if N else 0.0,
            timing_adapted=st.adapted_step == it.n,
        )

    def _update_feet(self, n: int, t_k: float, phase: str, stance: np.ndarray, steps_xy: np.ndarray) -> None:
        """Advance the feet references to t_k + delta; record touch-downs."""
        pr, plan, st = self.params, self.plan, self.state
        if n >= plan.n_steps or phase == "double" or len(steps_xy) == 0:
            st.feet_vel.update(left=np.zeros(3), right=np.zeros(3))
            return
        s = plan.steps[n]
        if st.swing_step_index != n:
            st.swing = SwingPlan()
            st.swing_step_index = n
        foot = s.swing_foot
        side = 1.0 if foot == "left" else -1.0
        elapsed, duration = self._swing_clock(n, t_k)
        # a shortened step has no time for the detour: the shortest route around the stance sole
        route = adapted_route(pr.crossing_swing) if st.adapted_step == n else pr.crossing_swing
        p, v = swing_step(
            st.feet_pos[foot], st.feet_vel[foot], steps_xy[0], stance, side,
            elapsed, duration, pr.sampling_time, pr.step_height,
            pr.foot_length, pr.foot_width, st.swing, SPEED_CAP_FACTOR * pr.swing_max_speed,
            route, pr.swing_max_accel,
        )
        st.feet_pos[foot], st.feet_vel[foot] = p, v
        st.feet_vel[other_foot(foot)] = np.zeros(3)
        if t_k + pr.sampling_time >= s.t_end - 1e-9:  # touch-down at the end of this sample
            st.feet_pos[foot] = np.array([p[0], p[1], 0.0])
            st.feet_vel[foot] = np.zeros(3)
            st.landed[:, 2 + n] = p[:2]  # where the foot is: the target, unless the swing saturated
