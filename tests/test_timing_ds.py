"""Step-timing adaptation decided in double support (docs/timing.md, "Double support").

In the double support of a step the coming single support may be shortened (``T_ds`` fixed: the
running ramp keeps its timing, the later ones come earlier). The claims: the model the search
checks is the QP of a plan whose step really is that much shorter; Proposition 1 holds for it
(QP and LP); what the search chooses is feasible (no false "feasible"), and it finds a timing
whenever a grid of timings has one; where the paper's rule finds a sub-region nothing changes;
and on the LIP a push in double support that the paper's rule cannot handle is recovered, found by
a scan, not tuned. States are drawn in the double supports of a straight walk, with the DCM at
and around the bounds of ``F^k(K_nu; lambda)``.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams
from ismpc_core.feasibility import feasibility_region
from ismpc_core.timing import lam, time_left_of

from helpers import assert_search_finds_a_timing, box_centre, mpc_at, REFERENCE_FIELDS, assert_fk_is_the_lp_range, dcm_at_bound, shortening_grid, step_with_and_without_timing

BAND = 1e-4  # m, Proposition 1's numerical band (test_feasibility)
TOL = 1e-9  # m
P = ISMPCParams(timing_adaptation=True)
GRID = 200

#: samples of double support: step n >= 2 (1-based) runs its double support over [n - 0.3, n) s
ds_sample = st.builds(lambda n, j: 100 * n - 30 + j, st.integers(2, 6), st.integers(0, 29))
eps_st = st.one_of(st.sampled_from([-2e-3, -3e-4, -1.5e-4, 1.5e-4, 3e-4, 2e-3]), st.floats(-5e-3, 5e-3))
d_frac_st = st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0.0, 1.0))


def shortened_plan(plan: FootstepPlan, n: int, d: float) -> FootstepPlan:
    """The plan with step ``n``'s (0-based) single support ``d`` seconds shorter and the later
    steps ``d`` seconds earlier: the straightforward model of the shortening."""
    steps = [dataclasses.replace(s, T_ss=s.T_ss - d) if i == n else
             dataclasses.replace(s, t_start=s.t_start - d) if i > n else s for i, s in enumerate(plan.steps)]
    return FootstepPlan(steps, plan.left_foot, plan.right_foot, plan.final_ds)


def _state_with_dcm(mpc, u):
    c = box_centre(mpc)
    return [c[0], c[1], P.com_height], [(u[0] - c[0]) * P.eta, (u[1] - c[1]) * P.eta, 0.0], c


def _problem(k, u=None, vel=None):
    mpc = mpc_at(P, k, mode="nonconvex")
    c = box_centre(mpc)
    if vel is not None:
        com, v, zmp = [c[0], c[1], P.com_height], [vel[0], vel[1], 0.0], c
    else:
        com, v, zmp = _state_with_dcm(mpc, u if u is not None else c)
    it = mpc.prepare(com, v, zmp)
    assert it.phase == "double"
    return mpc, it, mpc.timing_problem(it, ())


def _bounds(ex):
    """F^k bounds of an exact evaluation."""
    return feasibility_region(*ex.axes, _box(ex.bounds)).bounds


def _box(b):
    from ismpc_core.regions import ConvexRegion

    return ConvexRegion.box(*b, kind="K", priority=0)


def _place(k, nu, d_frac, bound, eps, other):
    """The DCM at ``bound`` (x_min, x_max, y_min, y_max) of F^k(K_nu) at the shortening ``d_frac``
    of the largest, moved ``eps`` outwards; the other coordinate at ``other`` of its range."""
    mpc, it, prob = _problem(k)
    assume(prob is not None and prob.max_shortening > 0.0)
    nu %= len(prob.regions)
    d = d_frac * prob.max_shortening
    b = _bounds(prob.exact(nu, d))
    mpc, it, prob = _problem(k, dcm_at_bound(b, bound, eps, other))
    return mpc, it, prob, nu, d


def _shortened(mpc, it, d):
    """(the controller after the double-support shortening d, its iteration)."""
    m = copy.deepcopy(mpc)
    m._shorten(it, d)
    return m, m.prepare(it.com_pos, it.com_vel, it.zmp)


@given(k=ds_sample, vel=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)), d_frac=d_frac_st,
       near_end=st.sampled_from([None, "delta", "max-delta"]))
def test_the_double_support_model_is_a_plan_with_a_shorter_single_support(k, vel, d_frac, near_end):
    """Held ramp + plan read ahead = the plan whose step is d shorter, later steps d earlier: the
    same F^k data (closed form of the search, and the QP's model after the shortening)."""
    mpc, it, prob = _problem(k, vel=vel)
    assume(prob is not None and prob.max_shortening > 0.0)
    dmax = prob.max_shortening
    d = {"delta": min(P.sampling_time, dmax), "max-delta": max(dmax - P.sampling_time, 0.0)}.get(
        near_end, d_frac * dmax)
    oracle = ISMPC(P, shortened_plan(mpc.plan, it.n, d), mode="nonconvex")
    oracle.state = copy.deepcopy(mpc.state)
    ref = oracle.prepare(it.com_pos, it.com_vel, it.zmp)
    _, it2 = _shortened(mpc, it, d)
    fast = prob.axes_at(d)
    for a in (0, 1):
        for got in (fast[a], it2.axis_feasibility[a]):
            assert abs(got.base_min - ref.axis_feasibility[a].base_min) < TOL
            assert abs(got.base_max - ref.axis_feasibility[a].base_max) < TOL
            assert abs(got.c1 - ref.axis_feasibility[a].c1) < TOL
    assert it2.phase == "double" and np.array_equal(it2.decision, ref.decision)


@given(k=ds_sample, nu=st.integers(0, 2), d_frac=d_frac_st, bound=st.integers(0, 3), eps=eps_st,
       other=st.floats(0.2, 0.8))
def test_proposition_1_holds_in_double_support_at_every_timing(k, nu, d_frac, bound, eps, other):
    """The QP after the shortening is solvable iff the DCM is in the closed-form F^k(K_nu;
    lambda), whose bounds are the extremes of x_u over the QP's constraint set (an LP)."""
    mpc, it, prob, nu, d = _place(k, nu, d_frac, bound, eps, other)
    margin = prob.exact(nu, d).margin
    assume(abs(margin) >= BAND)
    m, it2 = _shortened(mpc, it, d)
    idx = next(i for i, r in enumerate(it2.regions) if r.bounds == prob.regions[nu][1])
    assert abs(it2.region_feasibility[idx].margin(it2.dcm) - margin) < TOL
    vx, _, _ = m.solve(it2, idx)
    event(f"inside={margin > 0}")
    assert (vx is not None) == (margin > 0), f"margin {margin:.2e} m at shortening {d:.3f} s"
    fk = it2.region_feasibility[idx].bounds
    assert_fk_is_the_lp_range(m, it2, it2.regions[idx], fk)


def _grid_pairs(prob):
    grid = shortening_grid(prob, GRID)
    out = []
    for nu in range(len(prob.regions)):
        bound = prob.shortening_bound(nu)
        for d in grid:
            if d <= bound + 1e-12 and prob.exact(nu, d).margin >= BAND:
                out.append((nu, d))
    return out


@settings(max_examples=25)
@given(k=ds_sample, nu=st.integers(0, 2), d_frac=st.floats(0.05, 1.0), bound=st.integers(0, 3),
       eps=st.sampled_from([-1.5e-4, -4e-4, -1e-3, -3e-3]), other=st.floats(0.1, 0.9))
def test_the_double_support_choice_is_feasible_and_found_whenever_one_exists(k, nu, d_frac, bound, eps, other):
    """Outside every F^k at the planned timing: the chosen (sub-region, timing) is inside the
    exact F^k (no false "feasible"; the QP of that sample is optimal, the touch-down earlier and
    the single support not below min_single_support); and if any of 200 timings is feasible for
    some sub-region, a choice is made."""
    mpc, it, prob, nu, d = _place(k, nu, d_frac, bound, eps, other)
    assume(it.selection is not None and not it.selection.feasible)
    choice = assert_search_finds_a_timing(prob, _grid_pairs(prob))
    if choice is not None:
        m = copy.deepcopy(mpc)
        out = m.step(it.com_pos, it.com_vel, it.zmp)
        s = mpc.plan.steps[it.n]
        assert out.status == "optimal" and out.timing_adapted and out.phase == "double"
        assert out.touchdown_time < s.t_end - 1e-9
        assert out.touchdown_time - s.t_ss_start >= min(P.min_single_support, s.T_ss) - 1e-9


@settings(max_examples=12)
@given(k=ds_sample, off=st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05)),
       vel=st.tuples(st.floats(-0.4, 0.4), st.floats(-0.4, 0.4)))
def test_a_feasible_sub_region_in_double_support_leaves_everything_unchanged(k, off, vel):
    on, it, a, b = step_with_and_without_timing(P, k, off, vel)
    assume(it.selection is not None and it.selection.feasible)
    for name in REFERENCE_FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.touchdown_time == b.touchdown_time and not a.timing_adapted and on.state.ds_shift == 0.0


# -- the ideal LIP: the paper's push moved into a double support --------------------------------

#: where the push goes: into the 4th step's double support (3.7-4.0 s), at these offsets [s] and
#: scales of the paper's (100, 135) N for 0.1 s; the scan takes the first push that the paper's
#: rule (and the single-support adaptation) cannot handle and the double-support search recovers
OFFSETS = (0.0, 0.1, 0.2)
SCALES = (0.8, 0.9, 1.0)


def _lip(offset, scale, mode, timing, **params):
    from cosim.lip_run import run_scenario_lip
    from cosim.scenario import load_scenario

    sc = load_scenario("push_recovery")
    plan_step4 = 3.7  # the 4th step's double support starts here (initial 1.0 s, then 0.3 + 0.7 s steps)
    pu = dataclasses.replace(sc.pushes[0], time=round(plan_step4 + offset, 2),
                             force=tuple(scale * f for f in sc.pushes[0].force))
    # 8 s: the push, the steps it disturbs and 3 s of walking on (the scenario's 12 s add nothing here)
    return run_scenario_lip(dataclasses.replace(sc, pushes=[pu], duration=8.0), mode,
                            {"timing_adaptation": timing, **params})


def _adapted_in_double_support(r):
    return any(o.timing_adapted and o.phase == "double" for o in r.after_push)


def test_a_push_in_double_support_is_recovered_by_shortening_the_coming_single_support(monkeypatch):
    """Scan: the first push into the 4th double support that nonconvex alone and the adaptation
    from the single support on cannot handle (fallback QPs) and that nonconvex+timing recovers
    with every QP optimal, by a shortening decided in that double support (2.5 m/s swing: at 1.5 m/s the route around the stance sole
    does not fit the shortened single support, as for the paper's own push)."""
    found = None
    for offset in OFFSETS:
        for scale in SCALES:
            base = _lip(offset, scale, "nonconvex", False, swing_max_speed=2.5)
            if base.infeasible_samples == 0:
                continue
            r = _lip(offset, scale, "nonconvex", True, swing_max_speed=2.5)
            if r.recovered and _adapted_in_double_support(r):
                with monkeypatch.context() as mp:  # the adaptation from the single support on only
                    mp.setattr(ISMPC, "_double_support_problem", lambda self, it, obstacles: None)
                    single_only = _lip(offset, scale, "nonconvex", True, swing_max_speed=2.5)
                if not single_only.recovered:
                    found = (offset, scale, single_only, r)
                    break
        if found:
            break
    assert found is not None, "no push into the double support is recovered by the double-support search"
    offset, scale, single_only, r = found
    assert single_only.infeasible_samples > 0
    ss = r.adapted_single_supports
    assert ss and all(v >= r.mpc.params.min_single_support - 1e-9 for v in ss.values())
    assert min(ss.values()) < r.mpc.params.single_support_duration - 0.05


def test_the_double_support_bounds_are_affine_in_lambda_up_to_the_sampling():
    """Continuous time: the F^k bounds are affine in lambda in double support too (T_ds fixed, the
    running ramp does not move); the sampled horizon bends them, less than in single support
    (there 2 mm): the exact bounds stay within 0.1 mm of the secant through the planned and the
    shortest timing (1.4e-5 m measured), and the deviation is more than rounding (the bend is
    real, hence the exact checks)."""
    worst = 0.0
    for k in (170, 185, 199, 270, 290, 370, 385, 470):
        mpc, it, prob = _problem(k)
        if prob is None or prob.max_shortening <= 0.0:
            continue
        l0, l1 = lam(prob.eta, prob.time_left), lam(prob.eta, prob.shortest)
        for nu in range(len(prob.regions)):
            b0, b1 = _bounds(prob.exact(nu, 0.0)), _bounds(prob.exact(nu, prob.max_shortening))
            for t in np.linspace(0.1, 0.9, 9):
                d = prob.time_left - time_left_of(prob.eta, l0 + t * (l1 - l0))
                bt = _bounds(prob.exact(nu, d))
                worst = max(worst, max(abs(bt[i] - (b0[i] + t * (b1[i] - b0[i]))) for i in range(4)))
    assert 1e-9 < worst < 1e-4, worst
