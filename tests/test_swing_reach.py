"""The swing foot's reach: the time-varying part of the kinematic region (paper Sect. III-E).

Claim (``ismpc_core.swing.reach_box``): the first footstep must be reachable by the swing foot
before touch-down. The foot rises in place until ``H_START`` of the single support and moves
horizontally from then on (until touch-down at the latest), so at ``swing_max_speed`` per axis it
covers at most ``swing_max_speed * (T_ss - max(t_ss, H_START T_ss))``: during the in-place lift-off
window the reach is the whole horizontal window, not the time left. The box is centred on the
swing foot's current position and never shrinks below ``min_region_size``.

At the default ``swing_max_speed`` the cut never binds on a nominal walk, so the closed-loop
property runs at speeds around the one at which the nominal step is just reachable.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams
from ismpc_core.lip_sim import simulate_lip
from ismpc_core.swing import H_START, reach_box

P = ISMPCParams()

# a signed relative offset from a bound: both sides, from very close to well away
eps_st = st.tuples(st.sampled_from([-1.0, 1.0]), st.sampled_from([1e-9, 1e-6, 1e-3, 0.05, 0.3]))
xy_st = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))


def _reach(max_speed: float, t_ss: float, T_ss: float, min_size: float) -> float:
    """Half width of the reach box by its definition: speed times the horizontal time left, where
    the horizontal motion starts at H_START T_ss; at least half the minimum region size."""
    horizontal_start = H_START * T_ss
    time_left = T_ss - max(t_ss, horizontal_start)
    return max(max_speed * time_left, 0.5 * min_size)


@given(T_ss=st.sampled_from([0.3, 0.5, 0.7, 1.2]), which=st.sampled_from(["lift-off", "touch-down"]), eps=eps_st,
       speed=st.floats(0.05, 3.0), pos=xy_st, stance=xy_st, min_size=st.sampled_from([1e-3, 0.01, 0.05]))
def test_reach_box_half_width_is_the_speed_times_the_horizontal_time_left(T_ss, which, eps, speed, pos, stance,
                                                                          min_size):
    """Sampled at and around the two bounds of the reach's time dependence: the start of the
    horizontal window (H_START T_ss: before it the reach is constant, the foot is still rising in
    place) and touch-down (T_ss: the reach has shrunk to its floor, min_region_size / 2)."""
    sign, rel = eps
    bound = H_START * T_ss if which == "lift-off" else T_ss
    t_ss = min(max(bound * (1.0 + sign * rel), 0.0), T_ss)
    x0, x1, y0, y1 = reach_box(np.array([*pos, 0.0]), np.array(stance), t_ss, T_ss, speed, min_size)
    r = _reach(speed, t_ss, T_ss, min_size)
    dx, dy = pos[0] - stance[0], pos[1] - stance[1]  # centred on the swing foot (support frame)
    for lo, hi, c in ((x0, x1, dx), (y0, y1, dy)):
        assert 0.5 * (hi - lo) == pytest.approx(r, rel=1e-12, abs=1e-8)  # (the floor carries a 1e-9 pad)
        assert 0.5 * (hi + lo) == pytest.approx(c, abs=1e-12)
    if t_ss <= H_START * T_ss:
        # in the lift-off window the whole horizontal window is still ahead
        assert 0.5 * (x1 - x0) == pytest.approx(max(speed * (1.0 - H_START) * T_ss, 0.5 * min_size), rel=1e-12,
                                               abs=1e-8)


def _nominal_step_displacement(plan: FootstepPlan) -> float:
    """Largest per-axis distance a swing foot travels between its footsteps in the plan [m]."""
    last = {"left": np.array(plan.left_foot), "right": np.array(plan.right_foot)}
    d = 0.0
    for s in plan.steps:
        d = max(d, float(np.max(np.abs(np.array(s.target) - last[s.swing_foot]))))
        last[s.swing_foot] = np.array(s.target)
    return d


@pytest.mark.parametrize("eps", [-0.25, -0.1, 0.1])
def test_planned_footstep_is_reachable_from_the_swing_foot_at_a_low_swing_max_speed(eps):
    """Closed loop on the LIP with ``swing_max_speed`` at (1 + eps) times the speed at which the
    nominal step is just reachable from lift-off within the horizontal window: at every sample of a
    single support the QP's first footstep is within the reach of the swing foot where it is, i.e.
    during the lift-off window within ``swing_max_speed (1 - H_START) T_ss`` of the lift-off
    position. eps < 0: the cut binds from lift-off on; eps > 0: it does not bind at lift-off."""
    stride = 0.1
    base = FootstepPlan.from_walk(P, stride_x=stride, n_steps=4, first_swing="right")
    T_ss = P.single_support_duration
    speed = (1.0 + eps) * _nominal_step_displacement(base) / ((1.0 - H_START) * T_ss)
    params = P.replace(swing_max_speed=speed)
    plan = FootstepPlan.from_walk(params, stride_x=stride, n_steps=4, first_swing="right")
    mpc = ISMPC(params, plan, mode="standard")
    run = simulate_lip(mpc, plan.end_time)
    assert set(run.statuses) == {"optimal"}
    excess, lift_off_window, bound_reached = [], 0, 0
    for prev, o in zip(run.outputs[:-1], run.outputs[1:]):
        if o.phase != "single" or not len(o.footsteps):
            continue
        s = plan.steps[plan.step_index_at(o.time)]
        foot = (prev.lfoot_pos_ref if s.swing_foot == "left" else prev.rfoot_pos_ref)[:2]  # where prepare() saw it
        t_ss = o.time - s.t_ss_start
        r = _reach(speed, t_ss, s.T_ss, params.min_region_size)
        d = float(np.max(np.abs(o.footsteps[0] - foot)))
        excess.append(d - r)
        lift_off_window += t_ss < H_START * s.T_ss
        bound_reached += d > r - 1e-6
    assert lift_off_window > 0  # the property was checked in the lift-off window
    assert max(excess) <= 1e-6, f"planned footstep {max(excess):.4f} m beyond the swing foot's reach"
    if eps < 0:
        assert bound_reached > 0  # the cut did bind: the test is about the bound, not far from it


def test_reach_boxes_shared_across_subregions_equal_the_per_region_ones():
    """The bounded swing's reach boxes (the DART master's swing, issue #17) computed once per sample
    for what the sub-regions share (``_reach(memo=...)``) equal the ones computed afresh for each
    sub-region, at every single-support sample of the 0.87x push (crossing regions included)."""
    from cosim.lip_run import run_scenario_lip
    from cosim.master import DART_CROSSING_SWING, DART_SWING_MAX_ACCEL
    from cosim.scenario import load_scenario
    from ismpc_core import controller as ctl

    reachable, checked = ctl.ISMPC._reachable, []

    def compared(self, regions, n, t_k, stance):
        clock = self._swing_clock(n, t_k)
        adapted = self.state.adapted_step == n
        memo: dict = {}
        shared = [self._reach(n, stance, clock, r, adapted, memo) for r in regions]
        alone = [self._reach(n, stance, clock, r, adapted) for r in regions]
        assert shared == alone, (t_k, shared, alone)
        checked.append(len(regions))
        return reachable(self, regions, n, t_k, stance)

    params = {"swing_max_accel": DART_SWING_MAX_ACCEL, "crossing_swing": DART_CROSSING_SWING}
    ctl.ISMPC._reachable = compared
    try:
        run_scenario_lip(load_scenario("push_recovery").with_pushes_scaled(0.87), "nonconvex", params)
    finally:
        ctl.ISMPC._reachable = reachable
    assert len(checked) > 300 and max(checked) >= 3  # every single support, with the crossing regions
