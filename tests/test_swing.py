"""Swing-foot trajectory: lift-off and touch-down at rest, smooth re-targeting,
and crossing steps routed around the stance sole."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams
from ismpc_core.lip_sim import simulate_lip
from ismpc_core.controller import SPEED_CAP_FACTOR
from ismpc_core.swing import SwingPlan, swing_step

P = ISMPCParams()
DT = P.sampling_time
CAP = SPEED_CAP_FACTOR * P.swing_max_speed  # m/s, as the controller uses it


def _fly(start, targets, stance, side=-1.0, T_ss=0.7, route_around=True):
    """Run the swing over one single support; ``targets(i)`` gives the target at sample i."""
    pos, vel = np.array([*start, 0.0]), np.zeros(3)
    plan = SwingPlan()
    traj = [pos.copy()]
    vels = [vel.copy()]
    n = int(round(T_ss / DT))
    for i in range(n):
        pos, vel = swing_step(pos, vel, np.asarray(targets(i)), np.asarray(stance), side, i * DT, T_ss, DT,
                              P.step_height, P.foot_length, P.foot_width, plan, CAP,
                              "around" if route_around else "direct")
        traj.append(pos.copy())
        vels.append(vel.copy())
    return np.array(traj), np.array(vels), plan


def test_lift_off_and_touch_down_at_rest_on_target():
    traj, vels, _ = _fly((-0.2, -0.2), lambda i: (0.2, -0.2), (0.0, 0.0))
    assert np.allclose(traj[-1], [0.2, -0.2, 0.0]) and np.allclose(vels[-1], 0.0)
    assert np.allclose(vels[0], 0.0)
    assert abs(traj[:, 2].max() - P.step_height) < 1e-3
    assert np.all(traj[:, 2] >= -1e-12)


@given(jump=st.tuples(st.floats(-0.1, 0.1), st.floats(-0.05, 0.05)), at=st.integers(5, 55))
def test_retargeting_mid_swing_is_smooth(jump, at):
    """Moving the target mid-swing keeps position continuous and the speed within the cap."""
    base = np.array([0.2, -0.2])
    traj, vels, _ = _fly((-0.2, -0.2), lambda i: base + (np.array(jump) if i >= at else 0.0), (0.0, 0.0))
    steps = np.linalg.norm(np.diff(traj[:, :2], axis=0), axis=1)
    assert steps.max() <= CAP * DT + 1e-12  # no jump: at most the capped speed for one sample
    assert np.linalg.norm(vels[:, :2], axis=1).max() <= CAP + 1e-12
    assert np.allclose(traj[-1, :2], base + np.array(jump))  # still lands on the moved target


def _overlaps_stance(p, stance):
    return abs(p[0] - stance[0]) < P.foot_length - 1e-9 and abs(p[1] - stance[1]) < P.foot_width - 1e-9


@given(tx=st.floats(0.25, 0.35), ty=st.floats(-0.1, 0.1), sy=st.floats(-0.28, -0.13))
def test_crossing_step_never_sweeps_through_the_stance_sole(tx, ty, sy):
    stance = (0.0, 0.0)
    traj, _, plan = _fly((-0.2, sy), lambda i: (tx, ty), stance, side=-1.0)
    assert plan.y_start_phase is not None  # detected as crossing
    assert not any(_overlaps_stance(p, stance) for p in traj)
    assert np.allclose(traj[-1, :2], (tx, ty))


@given(tx=st.floats(0.25, 0.35), ty=st.floats(-0.1, 0.1), sy=st.floats(-0.28, -0.13))
def test_a_direct_crossing_swing_is_shorter_and_sweeps_over_the_stance_sole(tx, ty, sy):
    """crossing_swing = "direct": straight to the target (what a simulator without self-collision
    lets a swing planner do), never longer than the routed path; it may overlap the stance sole."""
    stance = (0.0, 0.0)
    direct, _, plan = _fly((-0.2, sy), lambda i: (tx, ty), stance, side=-1.0, route_around=False)
    around, _, _ = _fly((-0.2, sy), lambda i: (tx, ty), stance, side=-1.0)
    assert plan.y_start_phase is None
    assert np.allclose(direct[-1, :2], (tx, ty))
    length = lambda tr: np.linalg.norm(np.diff(tr[:, :2], axis=0), axis=1).sum()  # noqa: E731
    assert length(direct) <= length(around) + 1e-9
    d, s = np.array([tx + 0.2, ty - sy]), direct[:, :2] - np.array([-0.2, sy])
    assert np.abs(d[0] * s[:, 1] - d[1] * s[:, 0]).max() < 1e-9  # on the segment start -> target


def test_feet_references_in_a_walk_start_and_end_on_the_footsteps():
    plan = FootstepPlan.from_walk(P, stride_x=0.2, n_steps=4)
    mpc = ISMPC(P, plan, mode="standard")
    run = simulate_lip(mpc, plan.end_time + 0.5)
    last = run.outputs[-1]
    landed = mpc.state.landed
    assert np.allclose(last.lfoot_pos_ref[:2], landed[:, plan.final_index["left"]])
    assert np.allclose(last.rfoot_pos_ref[:2], landed[:, plan.final_index["right"]])
    z = np.array([[o.lfoot_pos_ref[2], o.rfoot_pos_ref[2]] for o in run.outputs])
    assert z.min() >= -1e-12 and z.max() <= P.step_height + 1e-9
    # in double support both feet are on the ground
    for o in run.outputs:
        if o.phase == "double":
            assert o.lfoot_pos_ref[2] == 0.0 and o.rfoot_pos_ref[2] == 0.0


def test_the_foot_moves_horizontally_only_once_clear_of_the_ground():
    """So that a foot placed next to a small obstacle lifts over it instead of scuffing it."""
    traj, vels, _ = _fly((-0.2, -0.2), lambda i: (0.3, -0.2), (0.0, 0.0))
    moving = np.linalg.norm(vels[:, :2], axis=1) > 1e-9
    assert moving.any()
    assert traj[moving, 2].min() >= 0.3 * P.step_height
