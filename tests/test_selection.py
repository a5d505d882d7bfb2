"""The paper's sub-region selection (Sect. IV-B, IV-C) as properties.

Random instants of a walk, random CoM states and random small obstacles near the
next footstep; the MPC in ``nonconvex`` mode decomposes K, checks F^k(K_nu) in
closed form and selects one sub-region. Each property is one claim of the paper
(or of the issue that specifies this implementation), checked with the solver.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams, Obstacle
from ismpc_core.decomposition import inflate_rect
from ismpc_core.lip_sim import Kick, lateral_kick_between_k1_and_k2, simulate_lip
from ismpc_core.selection import select_region

from helpers import box_centre, place_feet

P = ISMPCParams()
BAND = 1e-4  # m, numerical band around the F^k boundaries (see test_feasibility)


def _setup(k, off, vel, obstacles_rel, first_swing="right", shift=(0.0, 0.0), mirror=False, mode="nonconvex",
           crossing=True):
    """MPC at sample k; obstacles given relative to the candidate of the next footstep."""
    sx, sy = shift
    m = -1.0 if mirror else 1.0
    fs = first_swing if not mirror else ("left" if first_swing == "right" else "right")
    plan = FootstepPlan.from_walk(P, stride_x=0.2, n_steps=8, first_swing=fs,
                                  left_foot=(sx, sy + m * 0.1) if not mirror else (sx, sy + 0.1),
                                  right_foot=(sx, sy - m * 0.1) if not mirror else (sx, sy - 0.1))
    mpc = ISMPC(P, plan, mode=mode, crossing=crossing)
    mpc.state.k = k
    place_feet(mpc)
    n = min(plan.step_index_at(mpc.time), plan.n_steps - 1)
    tx, ty = plan.steps[n].target
    obstacles = [Obstacle(center=(tx + ox, ty + m * oy), size=(w, h)) for ox, oy, w, h in obstacles_rel]
    c = box_centre(mpc)
    com = [c[0] + off[0], c[1] + m * off[1], P.com_height]
    it = mpc.prepare(com, [vel[0], m * vel[1], 0.0], c, obstacles)
    return mpc, it, obstacles


obstacle_st = st.tuples(st.floats(-0.2, 0.2), st.floats(-0.1, 0.1), st.floats(0.02, 0.1), st.floats(0.02, 0.1))
scenario = dict(
    k=st.integers(0, 780),
    off=st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1)),
    vel=st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6)),
    obstacles_rel=st.lists(obstacle_st, max_size=2),
)


def _margins(it):
    return np.array([f.margin(it.dcm) for f in it.region_feasibility])


def _solvable(mpc, it, i):
    vx, vy, _ = mpc.solve(it, i)
    return vx is not None, vx, vy


@given(**scenario)
def test_soundness_selected_region_gives_a_solvable_qp_with_the_footstep_inside_it(k, off, vel, obstacles_rel):
    mpc, it, obstacles = _setup(k, off, vel, obstacles_rel)
    sel = it.selection
    assume(sel is not None and sel.feasible and sel.margins[sel.index] > BAND)
    ok, vx, vy = _solvable(mpc, it, sel.index)
    assert ok
    C = P.C
    f1 = np.array([vx[C], vy[C]])
    assert it.regions[sel.index].contains(f1 - it.stance, tol=1e-6)
    for ob in obstacles:  # off every (foot-inflated) obstacle
        x0, x1, y0, y1 = inflate_rect(P, ob.bounds)
        inside = x0 + 1e-6 < f1[0] < x1 - 1e-6 and y0 + 1e-6 < f1[1] < y1 - 1e-6
        assert not inside


@given(**scenario)
def test_completeness_no_feasible_region_means_every_qp_is_infeasible(k, off, vel, obstacles_rel):
    mpc, it, _ = _setup(k, off, vel, obstacles_rel)
    sel = it.selection
    assume(sel is not None and not sel.feasible and np.all(sel.margins < -BAND))
    for i in range(len(it.regions)):
        assert not _solvable(mpc, it, i)[0]


@given(**scenario)
def test_priority_and_robustness_of_the_selection(k, off, vel, obstacles_rel):
    _, it, _ = _setup(k, off, vel, obstacles_rel)
    sel = it.selection
    assume(sel is not None and sel.feasible)
    pr = np.array([r.priority for r in it.regions])
    m = _margins(it)
    feasible = m >= 0
    assert not np.any(pr[feasible] > pr[sel.index])  # priority
    top = feasible & (pr == pr[sel.index])
    assert m[sel.index] >= m[top].max() - 1e-9  # max-min distance to the boundary of F^k
    assert sel.index == np.flatnonzero(top & (m >= m[top].max() - 1e-9))[0]  # deterministic tie-break


@given(**scenario, shift=st.tuples(st.floats(-5, 5), st.floats(-5, 5)))
def test_translation_invariance(k, off, vel, obstacles_rel, shift):
    _, a, _ = _setup(k, off, vel, obstacles_rel)
    _, b, _ = _setup(k, off, vel, obstacles_rel, shift=shift)
    assume(a.selection is not None)
    assume(np.all(np.abs(a.selection.margins) > 1e-9))
    assert a.selection.index == b.selection.index
    assert [r.kind for r in a.regions] == [r.kind for r in b.regions]
    assert np.allclose(a.selection.margins, b.selection.margins, atol=1e-9)


@given(**scenario)
def test_mirroring_maps_the_selection_to_the_mirrored_subregion(k, off, vel, obstacles_rel):
    _, a, _ = _setup(k, off, vel, obstacles_rel)
    _, b, _ = _setup(k, off, vel, obstacles_rel, mirror=True)
    assume(a.selection is not None)
    assume(np.all(np.abs(a.selection.margins) > 1e-9))
    assert a.stance_foot != b.stance_foot
    ia, ib = a.selection.index, b.selection.index
    assert a.regions[ia].kind == b.regions[ib].kind
    ra, rb = a.regions[ia].bounds, b.regions[ib].bounds
    assert np.allclose([ra[0], ra[1], ra[2], ra[3]], [rb[0], rb[1], -rb[3], -rb[2]], atol=1e-9)


@given(k=scenario["k"], off=scenario["off"], vel=scenario["vel"])
def test_agreement_with_brute_force_enumeration(k, off, vel):
    """One QP per sub-region (mixed-integer by enumeration) + the same rule on the solver's verdicts."""
    mpc, it, _ = _setup(k, off, vel, [(0.0, 0.0, 0.04, 0.07)])
    sel = it.selection
    assume(sel is not None and np.all(np.abs(sel.margins) > BAND))
    verdicts = np.array([_solvable(mpc, it, i)[0] for i in range(len(it.regions))])
    pr = [r.priority for r in it.regions]
    brute_margins = np.where(verdicts, np.abs(sel.margins), -np.abs(sel.margins))
    brute = select_region(pr, brute_margins)
    assert brute.feasible == sel.feasible
    if sel.feasible:
        assert brute.index == sel.index


def test_reduction_to_standard_ismpc_without_obstacles_and_crossing():
    plan = FootstepPlan.from_walk(P, stride_x=0.2, n_steps=6)
    kicks = [Kick(3.3, (0.1, 0.15))]
    a = simulate_lip(ISMPC(P, plan, mode="standard"), plan.end_time, kicks)
    b = simulate_lip(ISMPC(P, plan, mode="nonconvex", crossing=False), plan.end_time, kicks)
    for oa, ob in zip(a.outputs, b.outputs):
        assert oa.status == ob.status
        assert np.array_equal(oa.com_pos_ref, ob.com_pos_ref)
        assert np.array_equal(oa.footsteps, ob.footsteps)


# -- closed loop on the LIP: the paper's two uses ---------------------------------------------

@pytest.mark.parametrize("mode", ["standard", "nonconvex"])
def test_lateral_push_recovered_by_a_crossing_step_only_in_nonconvex_mode(mode):
    t_kick = 4.45  # late in the 4th step's single support (paper Fig. 5 shows t = 4.45 s)
    plan = FootstepPlan.from_walk(P, stride_x=0.2, n_steps=12, first_swing="left")
    dv = lateral_kick_between_k1_and_k2(P, plan, t_kick)
    assert dv[1] > 0.1  # a real push towards the (left) support foot
    mpc = ISMPC(P, plan, mode=mode)
    run = simulate_lip(mpc, plan.end_time + 1.0, [Kick(t_kick, dv)])
    k = int(round(t_kick / P.sampling_time))
    if mode == "standard":
        assert run.outputs[k].status == "infeasible"
        return
    assert set(run.statuses) == {"optimal"}
    assert run.outputs[k].selected_kind in ("K2", "K3")
    crossing = mpc.state.landed[:, 2 + 3]  # the 4th step's footstep (right foot)
    stance = mpc.state.landed[:, plan.stance_index[3]]  # the left foot
    assert crossing[1] > stance[1] - P.foot_width  # laterally inside the stance band: a crossing
    assert abs(crossing[0] - stance[0]) >= P.foot_length - 1e-6  # in front of / behind, no overlap
    # the swing foot is routed around the stance sole: the soles never overlap during the step
    for o in run.outputs:
        if o.step_index == 4 and o.phase == "single":
            d = np.abs(o.rfoot_pos_ref[:2] - o.lfoot_pos_ref[:2])
            assert d[0] >= P.foot_length - 1e-6 or d[1] >= P.foot_width - 1e-6, o.time
    assert np.linalg.norm(run.outputs[-1].dcm - run.zmp[-1]) < 0.01


@pytest.mark.parametrize("mode", ["standard", "nonconvex"])
def test_small_obstacle_on_the_path_is_never_stepped_on_in_nonconvex_mode(mode):
    plan = FootstepPlan.from_walk(P, stride_x=0.2, n_steps=12, first_swing="left")
    ob = Obstacle(center=plan.steps[3].target, size=(0.04, 0.07))  # where the plan puts a foot
    mpc = ISMPC(P, plan, mode=mode)
    run = simulate_lip(mpc, plan.end_time + 1.0, obstacles=[ob])
    assert set(run.statuses) == {"optimal"}
    x0, x1, y0, y1 = ob.bounds
    hx, hy = P.foot_length / 2, P.foot_width / 2
    on = [n for n in range(plan.n_steps)
          if (x0 - hx < mpc.state.landed[0, 2 + n] < x1 + hx) and (y0 - hy < mpc.state.landed[1, 2 + n] < y1 + hy)]
    if mode == "standard":
        assert on == [3]  # the baseline steps on it
    else:
        assert on == []
