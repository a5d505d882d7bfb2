"""Step-timing adaptation chosen jointly with the sub-region (docs/timing.md) as properties.

States are drawn at instants of single support of a straight walk, with the DCM placed at and
around the bounds of ``F^k(K_nu; lambda)`` for a sub-region and a timing that hypothesis picks
(including the planned and the shortest timing), so that the claims are tested where they can
fail. ``BAND`` is Proposition 1's numerical band (see test_feasibility).
"""

from __future__ import annotations

import copy
import math

import numpy as np
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from ismpc_core import ISMPCParams
from ismpc_core.feasibility import feasibility_region
from ismpc_core.regions import ConvexRegion
from ismpc_core.timing import MIN_TIME_LEFT, lam, time_left_of

from helpers import assert_search_finds_a_timing, box_centre, mpc_at, REFERENCE_FIELDS, assert_fk_is_the_lp_range, dcm_at_bound, shortening_grid, step_with_and_without_timing

BAND = 1e-4  # m
P = ISMPCParams(timing_adaptation=True)
GRID = 200  # lambda values of the exhaustive checks

#: samples of single support: step n (1-based) runs its single support over [n, n + 0.7) s
ss_sample = st.builds(lambda n, j: 100 * n + j, st.integers(1, 5), st.integers(0, 66))
#: where the DCM goes relative to a bound of F^k: the bound plus eps, eps of either sign, often
#: just outside Proposition 1's band
eps_st = st.one_of(st.sampled_from([-2e-3, -3e-4, -1.5e-4, 1.5e-4, 3e-4, 2e-3]), st.floats(-5e-3, 5e-3))


def _fk(ex) -> tuple[float, float, float, float]:
    """F^k bounds of an exact evaluation (the sub-region as cut to the swing's reach)."""
    return feasibility_region(*ex.axes, ConvexRegion.box(*ex.bounds, kind="cut", priority=0)).bounds


def _state_with_dcm(mpc, u):
    """(com, vel, zmp) with the CoM on the ZMP box centre and the velocity that puts the DCM at ``u``."""
    c = box_centre(mpc)
    com = [c[0], c[1], P.com_height]
    vel = [(u[0] - c[0]) * P.eta, (u[1] - c[1]) * P.eta, 0.0]
    return com, vel, c


def _problem(k, u=None):
    mpc = mpc_at(P, k, mode="nonconvex")
    com, vel, zmp = _state_with_dcm(mpc, u if u is not None else box_centre(mpc))
    it = mpc.prepare(com, vel, zmp)
    return mpc, it, mpc.timing_problem(it, ())


def _place(k, nu, d_frac, bound, eps, other):
    """An MPC at sample k with the DCM at ``bound`` (0..3: x_min, x_max, y_min, y_max) of
    F^k(K_nu) at the shortening ``d_frac`` of the largest, moved by ``eps`` outwards; the other
    coordinate at the fraction ``other`` of F^k's range on its axis."""
    mpc, it, prob = _problem(k)
    assume(prob is not None and prob.max_shortening > 0.0)
    nu = nu % len(prob.candidates)
    d = d_frac * prob.max_shortening
    ex = prob.exact(nu, d)
    assume(ex.margin is not None)
    b = _fk(ex)
    mpc, it, prob = _problem(k, dcm_at_bound(b, bound, eps, other))
    return mpc, it, prob, nu, d


def _solve_at(mpc, it, d, kind):
    """The QP of ``it``'s state with the touch-down ``d`` earlier, for the sub-region of ``kind``:
    (solvable, its F^k margin, the iteration)."""
    m = copy.deepcopy(mpc)
    m._shorten(it, d)
    it2 = m.prepare(it.com_pos, it.com_vel, it.zmp)
    idx = next(i for i, r in enumerate(it2.regions) if r.kind == kind)
    vx, _, _ = m.solve(it2, idx)
    return vx is not None, it2.region_feasibility[idx].margin(it2.dcm), m, it2, idx


d_frac_st = st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0.0, 1.0))


@given(k=ss_sample, nu=st.integers(0, 2), d_frac=d_frac_st, bound=st.integers(0, 3), eps=eps_st,
       other=st.floats(0.2, 0.8))
def test_proposition_1_extended_to_the_timing(k, nu, d_frac, bound, eps, other):
    """The QP with the touch-down brought forward by ``d`` is solvable iff the DCM lies in the
    closed-form F^k(K_nu; lambda(d)); and that closed form is the one the QP's own model gives."""
    mpc, it, prob, nu, d = _place(k, nu, d_frac, bound, eps, other)
    ex = prob.exact(nu, d)
    kind = mpc._first_step_regions(it.stance, it.stance_foot, ())[nu].kind
    assume(abs(ex.margin) >= BAND)
    solvable, margin_qp, _, _, _ = _solve_at(mpc, it, d, kind)
    event(f"inside={ex.margin > 0} kind={kind}")
    assert abs(margin_qp - ex.margin) < 1e-9
    assert solvable == (ex.margin > 0), f"margin {ex.margin:.2e} m at shortening {d:.3f} s"


@given(k=ss_sample, nu=st.integers(0, 2), d_frac=d_frac_st)
def test_extended_fk_bounds_equal_lp_extremes(k, nu, d_frac):
    """F^k(K_nu; lambda) is the range of x_u over the shortened QP's constraint set (an LP)."""
    mpc, it, prob = _problem(k)
    assume(prob is not None and prob.max_shortening > 0.0)
    nu %= len(prob.candidates)
    d = d_frac * prob.max_shortening
    ex = prob.exact(nu, d)
    assume(ex.margin is not None)
    kind = mpc._first_step_regions(it.stance, it.stance_foot, ())[nu].kind
    _, _, m, it2, idx = _solve_at(mpc, it, d, kind)
    fk = _fk(ex)
    assert_fk_is_the_lp_range(m, it2, it2.regions[idx], fk)


def _grid(prob):
    """The shortenings [s] of GRID lambda values from the planned to the shortest timing."""
    return shortening_grid(prob, GRID)


def _feasible_pairs(prob, grid):
    """(nu, d) of the grid with the DCM at least BAND inside F^k(K_nu; d) and d within K_nu's
    route bound."""
    out = []
    for nu in range(len(prob.candidates)):
        bound = prob.shortening_bound(nu)
        for d in grid:
            if d <= bound + 1e-12:
                m = prob.exact(nu, d).margin
                if m is not None and m >= BAND:
                    out.append((nu, d, m))
    return out


#: cases of the exhaustive properties (each checks a 200-value grid per sub-region)
exhaustive = settings(max_examples=25)


@exhaustive
@given(k=ss_sample, nu=st.integers(0, 2), d_frac=st.floats(0.05, 1.0), bound=st.integers(0, 3),
       eps=st.sampled_from([-1.5e-4, -4e-4, -1e-3, -3e-3]), other=st.floats(0.1, 0.9))
def test_selection_finds_a_feasible_timing_whenever_one_exists(k, nu, d_frac, bound, eps, other):
    """Outside every F^k at the planned timing: if any (nu, lambda) of a 200-value lambda grid
    keeps the QP solvable, the selection returns a feasible (sub-region, timing), and the QP of
    that sample is then optimal. The DCM is placed just inside a bound of one F^k(K_nu; lambda),
    so that the feasible set is small."""
    mpc, it, prob, nu, d = _place(k, nu, d_frac, bound, eps, other)
    assume(it.selection is not None and not it.selection.feasible)
    choice = assert_search_finds_a_timing(prob, _feasible_pairs(prob, _grid(prob)))
    if choice is not None:
        out = copy.deepcopy(mpc).step(it.com_pos, it.com_vel, it.zmp)
        assert out.status == "optimal" and out.timing_adapted


@exhaustive
@given(k=ss_sample, nu=st.integers(0, 2), d_frac=st.floats(0.05, 1.0), bound=st.integers(0, 3),
       eps=st.sampled_from([-3e-4, -1e-3, -3e-3, -6e-3]), other=st.floats(0.1, 0.9))
def test_the_touch_down_change_is_minimal_within_the_chosen_priority(k, nu, d_frac, bound, eps, other):
    """No smaller shortening (by more than 5 ms) gives any sub-region of the chosen priority the
    margin the rule aims at (timing_margin); and no higher priority admits a feasible timing."""
    mpc, it, prob, nu, d = _place(k, nu, d_frac, bound, eps, other)
    assume(it.selection is not None and not it.selection.feasible)
    choice = prob.solve()
    assume(choice is not None)
    top = prob.candidates[choice.index].priority
    grid = _grid(prob)
    for n, c in enumerate(prob.candidates):
        bound_n = prob.shortening_bound(n)
        for dd in grid:
            if dd > bound_n + 1e-12:
                continue
            m = prob.exact(n, dd).margin
            if m is None:
                continue
            if c.priority > top:
                assert m < BAND, f"priority {c.priority} feasible at {dd:.3f} s, chose priority {top}"
            elif c.priority == top and dd < choice.delta_t - 5e-3:
                assert m < P.timing_margin, f"sub-region {n} has {m:.2e} m at {dd:.3f} < {choice.delta_t:.3f} s"


@given(k=ss_sample, off=st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05)),
       vel=st.tuples(st.floats(-0.4, 0.4), st.floats(-0.4, 0.4)))
def test_a_feasible_sub_region_at_the_planned_timing_leaves_the_timing_and_the_choice_unchanged(k, off, vel):
    """Rule 1: when the paper's rule finds a feasible sub-region, the adaptation changes nothing:
    the same outputs as the paper's method, bit for bit, and the touch-down stays planned."""
    on, it, a, b = step_with_and_without_timing(P, k, off, vel)
    assume(it.selection is not None and it.selection.feasible)
    for name in REFERENCE_FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.selected_index == b.selected_index and a.touchdown_time == b.touchdown_time
    assert not a.timing_adapted and on.state.clock_shift == 0.0


@settings(max_examples=8)
@given(kick_t=st.floats(0.0, 0.3), scale=st.sampled_from([0.9, 1.0, 1.15, 1.3]),
       min_ss=st.sampled_from([0.2, 0.35, 0.45, 0.5, 0.55, 0.65]), direction=st.sampled_from([1.0, -1.0]))
def test_adapted_touch_downs_stay_within_their_bounds(kick_t, scale, min_ss, direction):
    """In closed loop on the LIP, with lateral kicks that call for a shorter step: every adapted
    single support lasts at least min_single_support, no touch-down comes later than planned,
    and the shortening only grows within a step. (min_single_support values around the
    shortenings the kicks need, so that the bound binds.)"""
    from ismpc_core import ISMPC, FootstepPlan
    from ismpc_core.lip_sim import Kick, lateral_kick_between_k1_and_k2, simulate_lip

    p = P.replace(min_single_support=min_ss)
    plan = FootstepPlan.from_walk(p, stride_x=0.2, n_steps=5, first_swing="right")
    t_kick = 2.0 + round(kick_t / p.sampling_time) * p.sampling_time  # single support of step 2
    dv = lateral_kick_between_k1_and_k2(p, plan, t_kick)
    dv = (scale * dv[0], scale * direction * dv[1])  # towards the stance foot, or away from it
    run = simulate_lip(ISMPC(p, plan, mode="nonconvex"), plan.end_time + 0.5, [Kick(t_kick, dv)])
    outs = run.outputs
    starts, prev_td = {}, {}
    for o in outs:
        n = o.step_index
        if o.phase == "single":
            starts.setdefault(n, o.time)
        if 1 <= n <= plan.n_steps:
            if n in prev_td:
                assert o.touchdown_time <= prev_td[n] + 1e-12, "a touch-down moved later"
                if o.touchdown_time < prev_td[n] - 1e-12:  # shortened at this sample: not closer than
                    assert o.touchdown_time - o.time >= max(MIN_TIME_LEFT, p.sampling_time) - 1e-9  # allowed
            prev_td[n] = o.touchdown_time
            assert o.touchdown_time <= plan.steps[n - 1].t_end + 1e-9  # never later than planned
            if o.timing_adapted:
                assert o.touchdown_time - starts[n] >= min(min_ss, plan.steps[n - 1].T_ss) - 1e-9
    event(f"adapted={any(o.timing_adapted for o in outs)}")


def test_the_secant_bends_little():
    """The exact F^k bounds stay within 2 mm of the line through the planned and the shortest
    timing (the continuous-time law is exactly affine in lambda; the sampled horizon bends it),
    which is why a few secant refinements suffice."""
    worst = 0.0
    for k in (100, 130, 160, 230, 345, 420):
        mpc, it, prob = _problem(k)
        if prob is None or prob.max_shortening <= 0.0:
            continue
        l0, l1 = lam(prob.eta, prob.time_left), lam(prob.eta, prob.shortest)
        for nu in range(len(prob.candidates)):
            e0, e1 = prob.exact(nu, 0.0), prob.exact(nu, prob.max_shortening)
            if e0.margin is None or e1.margin is None:
                continue
            b0 = feasibility_region(*e0.axes, ConvexRegion.box(*prob.candidates[nu].bounds, kind="c", priority=0)).bounds
            b1 = feasibility_region(*e1.axes, ConvexRegion.box(*prob.candidates[nu].bounds, kind="c", priority=0)).bounds
            for t in np.linspace(0.1, 0.9, 9):
                lt = l0 + t * (l1 - l0)
                d = prob.time_left - time_left_of(prob.eta, lt)
                ex = prob.exact(nu, d)
                bt = feasibility_region(*ex.axes, ConvexRegion.box(*prob.candidates[nu].bounds, kind="c",
                                                                   priority=0)).bounds
                worst = max(worst, max(abs(bt[i] - (b0[i] + t * (b1[i] - b0[i]))) for i in range(4)))
    assert 0.0 < worst < 2e-3, worst
    assert math.isfinite(worst)
