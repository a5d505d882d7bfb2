"""Closed-loop walks on an ideal LIP (paper Sect. III): constraints hold at every sample,
kicks inside F^k are recovered, kicks that leave it are reported infeasible."""

from __future__ import annotations

import numpy as np
import pytest

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams
from ismpc_core.lip_sim import Kick, simulate_lip

P = ISMPCParams()
N_STEPS = 12


def _walk(mode="standard", kicks=(), n_steps=N_STEPS, duration=None):
    plan = FootstepPlan.from_walk(P, stride_x=0.2, n_steps=n_steps, first_swing="right")
    mpc = ISMPC(P, plan, mode=mode)
    run = simulate_lip(mpc, duration or plan.end_time + 1.0, kicks)
    return plan, mpc, run


@pytest.fixture(scope="module")
def nominal():
    return _walk()


def test_all_qps_optimal(nominal):
    _, _, run = nominal
    assert set(run.statuses) == {"optimal"}


def test_zmp_inside_the_moving_box_at_every_sample(nominal):
    _, _, run = nominal
    for o, z in zip(run.outputs, run.zmp):
        err = np.abs(z - o.zmp_box_centre)
        assert err[0] <= P.footprint_x / 2 + 1e-6 and err[1] <= P.footprint_y / 2 + 1e-6, o.time


def test_com_bounded_with_respect_to_the_zmp(nominal):
    _, _, run = nominal
    d = np.array([np.linalg.norm(c - z) for c, z in zip(run.com, run.zmp)])
    assert d.max() < 0.15  # never diverges: the CoM stays within 15 cm of the ZMP
    # at the end the robot stands: DCM, CoM and ZMP converge
    assert np.linalg.norm(run.outputs[-1].dcm - run.zmp[-1]) < 0.01


def test_footsteps_inside_their_kinematic_regions(nominal):
    plan, mpc, _ = nominal
    landed = mpc.state.landed
    for n, s in enumerate(plan.steps):
        f = landed[:, 2 + n]
        f0 = landed[:, plan.stance_index[n]]
        side = 1.0 if s.swing_foot == "left" else -1.0
        dx, dy = f - f0
        assert abs(dx) <= P.kar_x / 2 + 1e-6
        assert abs(dy - side * P.lateral_displacement) <= P.kar_y / 2 + 1e-6
    # footstep optimisation tracks the plan closely when nothing disturbs it
    cand = np.array([s.target for s in plan.steps]).T
    assert np.max(np.abs(landed[:, 2:] - cand)) < 0.01


def _kick_scale_at_limit(t, direction):
    """Smallest CoM velocity kick along ``direction`` that takes the DCM out of F^k(K-bar) at t."""
    plan = FootstepPlan.from_walk(P, stride_x=0.2, n_steps=N_STEPS)
    mpc = ISMPC(P, plan, mode="standard")
    run = simulate_lip(mpc, t)
    com = run.com[-1] if run.com else np.zeros(2)
    o = run.outputs[-1]
    # reconstruct the plant state at t from the last reference (ideal tracking)
    it = mpc.prepare([*o.com_pos_ref[:2], P.com_height], [*o.com_vel_ref[:2], 0.0], o.zmp_ref)
    fk = it.fk(0)
    u = it.dcm
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    lo, hi = 0.0, 5.0
    for _ in range(60):
        mid = (lo + hi) / 2
        if fk.margin(u + d * mid) > 0:
            lo = mid
        else:
            hi = mid
    return lo * P.eta, com  # DCM shift s needs a velocity kick of s * eta


@pytest.mark.parametrize("fraction, expect_ok", [(0.7, True), (1.5, False)])
def test_velocity_kick_inside_fk_is_recovered_outside_is_reported(fraction, expect_ok):
    t_kick = 4.5  # mid single support of the 4th step
    direction = (0.3, 1.0)
    limit, _ = _kick_scale_at_limit(t_kick, direction)
    d = np.asarray(direction) / np.linalg.norm(direction)
    dv = tuple(fraction * limit * d)
    plan, mpc, run = _walk(kicks=[Kick(t_kick, dv)])
    k = int(round(t_kick / P.sampling_time))
    out = run.outputs[k]
    assert out.status == ("optimal" if expect_ok else "infeasible")
    assert (out.margin > 0) == expect_ok
    for o in run.outputs:  # references stay finite either way
        assert np.all(np.isfinite(o.com_pos_ref)) and np.all(np.isfinite(o.footsteps))
    if expect_ok:
        assert set(run.statuses) == {"optimal"}
        assert np.linalg.norm(run.outputs[-1].dcm - run.zmp[-1]) < 0.01  # recovered, standing
