"""Factories shared by the tests: MPC instances at arbitrary instants and random states."""

from __future__ import annotations

import numpy as np

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams


def mpc_at(params: ISMPCParams, k: int, mode: str = "standard", n_steps: int = 8, stride_x: float = 0.2,
           first_swing: str = "right", crossing: bool = True, solver: str = "daqp") -> ISMPC:
    """A fresh MPC on a straight walk, moved to sample ``k`` (candidate footsteps taken as landed)."""
    plan = FootstepPlan.from_walk(params, stride_x=stride_x, n_steps=n_steps, first_swing=first_swing)
    mpc = ISMPC(params, plan, mode=mode, crossing=crossing, solver=solver)
    mpc.state.k = int(k)
    place_feet(mpc)
    return mpc


def place_feet(mpc: ISMPC) -> None:
    """Put the feet references where a nominal walk has them at the current instant: the swing foot
    on the straight line from its lift-off footstep to its candidate target, by swing progress."""
    from ismpc_core.swing import H_END, H_START

    plan, st, t = mpc.plan, mpc.state, mpc.time
    last = {"left": st.landed[:, 0].copy(), "right": st.landed[:, 1].copy()}
    for n, s in enumerate(plan.steps):
        if t < s.t_end - 1e-9:
            if t >= s.t_ss_start - 1e-9:
                phi = np.clip(((t - s.t_ss_start) / s.T_ss - H_START) / (H_END - H_START), 0.0, 1.0)
                last[s.swing_foot] = last[s.swing_foot] + phi * (st.landed[:, 2 + n] - last[s.swing_foot])
            break
        last[s.swing_foot] = st.landed[:, 2 + n].copy()
    for f in ("left", "right"):
        st.feet_pos[f] = np.array([*last[f], 0.0])


def box_centre(mpc: ISMPC, zmp_guess=None) -> np.ndarray:
    """Centre of the moving ZMP box at the current instant [m] (from the plan's candidates)."""
    from ismpc_core.zmp_constraint import centre_rows

    plan = mpc.plan
    t = np.array([mpc.time])
    M = centre_rows(plan.anchor_weights, plan.ramp_starts, plan.ramp_durations, t)
    return np.array([(M @ mpc.state.landed[0])[0], (M @ mpc.state.landed[1])[0]])


def lp_dcm_range(mpc: ISMPC, it, axis: int, first_bounds) -> tuple[float, float]:
    """min and max of x_u over the QP's constraint set (ZMP + kinematic) of ``it``'s ``axis``, by
    HiGHS: the independent check of the closed-form F^k (Proposition 1)."""
    from scipy.optimize import linprog

    m = it.models[axis]
    prob = mpc._qp.build(m, 0.0, first_bounds)
    A, lb, ub = prob.A[1:], prob.lb[1:], prob.ub[1:]
    A_ub = np.vstack([A, -A])
    b_ub = np.concatenate([ub, -lb])
    obj = np.concatenate([m.g, m.tD])
    const = m.alpha * m.z0 + m.t_known
    out = []
    for sign in (1.0, -1.0):
        r = linprog(sign * obj, A_ub=A_ub, b_ub=b_ub, bounds=(None, None), method="highs")
        if r.status != 0:
            raise AssertionError(r.message)
        out.append(const + sign * r.fun)
    return out[0], out[1]


#: the references a step outputs, compared bit for bit where the timing adaptation must change nothing
REFERENCE_FIELDS = ("com_pos_ref", "com_vel_ref", "zmp_ref", "zmp_vel_ref", "lfoot_pos_ref", "rfoot_pos_ref",
                    "footsteps")


def step_with_and_without_timing(params: ISMPCParams, k: int, off, vel):
    """The nonconvex MPC at sample ``k`` with the timing adaptation on and off, stepped from the
    same state: the ZMP box's centre moved by ``off`` [m], CoM velocity ``vel`` [m/s]. Returns
    (mpc with timing on, its iteration before the step, output on, output off)."""
    on = mpc_at(params, k, mode="nonconvex")
    off_ = mpc_at(params.replace(timing_adaptation=False), k, mode="nonconvex")
    c = box_centre(on)
    com, v, z = [c[0] + off[0], c[1] + off[1], params.com_height], [vel[0], vel[1], 0.0], c
    it = on.prepare(com, v, z)
    return on, it, on.step(com, v, z), off_.step(com, v, z)


def shortening_grid(prob, n: int) -> list[float]:
    """The shortenings [s] of ``n`` lambda values, evenly spaced from the planned to the shortest
    timing of a timing problem ``prob`` (lambda = exp(-eta time_left))."""
    from ismpc_core.timing import lam, time_left_of

    lams = np.linspace(lam(prob.eta, prob.time_left), lam(prob.eta, prob.shortest), n)
    return [max(0.0, prob.time_left - time_left_of(prob.eta, float(v))) for v in lams]


def assert_fk_is_the_lp_range(m, it, region, fk, tol: float = 1e-7) -> None:
    """F^k bounds ``fk`` = (xu_min, xu_max, yu_min, yu_max) [m] are the extremes of x_u over the
    QP's constraint set with the first footstep in ``region`` (an LP per axis and direction)."""
    x0, x1, y0, y1 = region.bounds
    for axis, first in ((0, (x0, x1)), (1, (y0, y1))):
        lo, hi = lp_dcm_range(m, it, axis, first)
        assert abs(lo - fk[2 * axis]) < tol and abs(hi - fk[2 * axis + 1]) < tol


def dcm_at_bound(fk, bound: int, eps: float, other: float) -> list[float]:
    """A DCM [m] at bound ``bound`` (0..3: x_min, x_max, y_min, y_max) of F^k bounds ``fk``,
    moved ``eps`` outwards (negative: inwards); the other coordinate at the fraction ``other``
    of its range: where a property about F^k's boundary can fail."""
    axis, side = divmod(bound, 2)
    u = [0.0, 0.0]
    u[axis] = fk[bound] + (eps if side else -eps)
    o = 1 - axis
    u[o] = fk[2 * o] + other * (fk[2 * o + 1] - fk[2 * o])
    return u


def assert_search_finds_a_timing(prob, pairs: list):
    """The timing search's completeness and soundness on one sample: if any (sub-region, timing) of
    the grid ``pairs`` is feasible, ``prob.solve()`` chooses one, and a choice lies inside the exact
    F^k at its timing. Returns the choice (None if there is none)."""
    from hypothesis import event

    choice = prob.solve()
    event(f"grid feasible={bool(pairs)} chosen={choice is not None}")
    if pairs:
        assert choice is not None, f"{len(pairs)} feasible grid pairs, e.g. {pairs[0]}"
    if choice is not None:
        assert prob.exact(choice.index, choice.delta_t).margin >= 0.0
    return choice
