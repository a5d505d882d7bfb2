"""Footstep plan: generation from a walk command or a list, and time queries."""

import numpy as np
import pytest

from ismpc_core import FootstepPlan, ISMPCParams

P = ISMPCParams()


def test_walk_alternates_feet_with_lateral_displacement():
    plan = FootstepPlan.from_walk(P, stride_x=0.2, n_steps=6, first_swing="right")
    feet = [s.swing_foot for s in plan.steps]
    assert feet == ["right", "left"] * 3
    ys = np.array([s.target[1] for s in plan.steps])
    assert np.allclose(ys, [-0.1, 0.1] * 3)
    xs = np.array([s.target[0] for s in plan.steps])
    assert np.allclose(xs, 0.2 * np.arange(1, 7))


def test_fourth_step_single_support_starts_at_4s_with_paper_timing():
    # the paper pushes "at t = 4 s (the beginning of the single support phase of the fourth step)"
    plan = FootstepPlan.from_walk(P, n_steps=8)
    assert plan.steps[3].t_ss_start == pytest.approx(4.0)
    assert plan.step_index_at(4.0) == 3 and plan.phase_at(4.0) == "single"
    assert plan.phase_at(3.99) == "double"
    assert plan.support_foot_at(4.0) == plan.steps[3].stance_foot


def test_after_the_plan_the_robot_stands():
    plan = FootstepPlan.from_walk(P, n_steps=2)
    assert plan.step_index_at(plan.end_time + 0.5) == 2
    assert plan.phase_at(plan.end_time + 0.5) == "double"


def test_explicit_footsteps_and_errors():
    plan = FootstepPlan.from_footsteps(P, [(0.1, -0.1, "right"), (0.2, 0.1, "left")], (0, 0.1), (0, -0.1))
    assert plan.n_steps == 2 and plan.steps[1].t_start == pytest.approx(1.7)
    with pytest.raises(ValueError, match="alternate"):
        FootstepPlan.from_footsteps(P, [(0.1, -0.1, "right"), (0.2, -0.1, "right")], (0, 0.1), (0, -0.1))
    with pytest.raises(ValueError, match="foot must be"):
        FootstepPlan.from_footsteps(P, [(0.1, -0.1, "middle")], (0, 0.1), (0, -0.1))
    with pytest.raises(ValueError, match="finite"):
        FootstepPlan.from_footsteps(P, [(np.nan, -0.1, "right")], (0, 0.1), (0, -0.1))
    with pytest.raises(ValueError, match="n_steps"):
        FootstepPlan.from_walk(P, n_steps=-1)
