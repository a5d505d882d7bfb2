"""ISMPC.replay_at: a logged sample's iteration rebuilt from what a log holds (the plots' view).

Claim: put at sample k with the footsteps that had landed, the feet references at t_k and the
plan clock's lead, a fresh controller's ``prepare`` gives the same sub-regions, F^k and selection
as the controller that ran up to k, for samples in double and single support.
"""

from __future__ import annotations

import numpy as np
import pytest

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams, Obstacle

P = ISMPCParams()
PLAN = FootstepPlan.from_walk(P, 0.2, 0.0, 6, "right", (0.0, 0.1), (0.0, -0.1))
OBSTACLES = [Obstacle(center=(0.6, -0.1), size=(0.04, 0.07))]


def _live_run(n: int):
    """The controller and its (measured) inputs at every sample up to n, on the ideal LIP."""
    from ismpc_core.lip import discrete_lip

    mpc = ISMPC(P, PLAN, mode="nonconvex")
    A, B = discrete_lip(P.eta, P.sampling_time)
    x, y = np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0])
    samples = []
    for _ in range(n):
        inputs = ([x[0], y[0], P.com_height], [x[1], y[1], 0.0], [x[2], y[2]])
        samples.append((mpc.get_state(), inputs))
        out = mpc.step(*inputs, OBSTACLES)
        x, y = A @ x + B * out.zmp_vel_ref[0], A @ y + B * out.zmp_vel_ref[1]
    return mpc, samples


@pytest.mark.parametrize("k", [0, 50, 130, 160, 240, 330])  # standing, first double support, single supports
def test_a_replay_at_k_prepares_the_iteration_the_run_had(k):
    live, samples = _live_run(k + 1)
    state, inputs = samples[k]
    live.set_state(state)
    want = live.prepare(*inputs, OBSTACLES)
    fresh = ISMPC(P, PLAN, mode="nonconvex")
    fresh.replay_at(k, state.landed, state.feet_pos, clock_shift=state.clock_shift, adapted_step=state.adapted_step)
    got = fresh.prepare(*inputs, OBSTACLES)
    assert (got.n, got.phase, got.t_k) == (want.n, want.phase, want.t_k)
    assert got.selection == want.selection
    assert [r.kind for r in got.regions] == [r.kind for r in want.regions]
    assert [f.bounds for f in got.region_feasibility] == [f.bounds for f in want.region_feasibility]
    assert fresh.state.k == k and fresh.state.warm == {}


def test_replay_at_rejects_footsteps_of_another_plan():
    mpc = ISMPC(P, PLAN)
    with pytest.raises(ValueError, match="landed: expected shape"):
        mpc.replay_at(10, np.zeros((2, 3)))
