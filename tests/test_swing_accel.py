"""A swing reference the DART plant can follow (issue #17): with ``swing_max_accel`` = A > 0 the swing
foot's horizontal acceleration stays under A per axis, its speed under the cap, and the MPC's
reach model (ismpc_core.swing.accel_reach_box) and the timing's shortest step (route_time) are
the bounded swing's own.

Tolerance: the acceleration is the velocity difference of one sample over the sample time, i.e.
the sample's mean acceleration; the bounded profile's acceleration is piecewise constant and under
A, so that mean is under A up to rounding: ``A (1 + 1e-9) + 1e-9`` m/s^2. Landing: within 1e-6 m
of the target, at rest within 1e-6 m/s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ismpc_core import ISMPCParams
from ismpc_core.swing import (CROSSING_CLEARANCE, H_START, SPEED_CAP_FACTOR, SwingPlan, accel_reach_box,
                              crossing_route, route_time, swing_step)
from ismpc_core.swing_profile import bang_bang, min_accel, min_time, reach_interval

P = ISMPCParams()
DT = P.sampling_time
L, W = P.foot_length, P.foot_width
CAP = SPEED_CAP_FACTOR * P.swing_max_speed  # the controller's speed cap (norm) [m/s]
AXIS_CAP = CAP / math.sqrt(2.0)  # the bounded swing's cap per axis [m/s]
STANCE = np.zeros(2)

#: limits at and around the scan's range (m/s^2)
accel_st = st.one_of(st.sampled_from([6.0, 8.0, 10.0, 14.0]), st.floats(4.0, 30.0))
T_st = st.sampled_from([0.4, 0.5, 0.7])


def _tol(A: float) -> float:
    return A * (1.0 + 1e-9) + 1e-9


def _fly(start, target, T_ss, A, route="tangent", jump=None):
    """Positions and velocities (n+1, 3) of a right-foot swing (side -1) around the stance sole at
    the origin; ``jump(i, pos, vel)`` may return a new target before sample i."""
    pos, vel, plan = np.array([*start, 0.0]), np.zeros(3), SwingPlan()
    target = np.asarray(target, dtype=float)
    ps, vs = [pos.copy()], [vel.copy()]
    for i in range(int(round(T_ss / DT))):
        if jump is not None:
            new = jump(i, pos, vel)
            if new is not None:
                target = np.asarray(new, dtype=float)
        pos, vel = swing_step(pos, vel, target, STANCE, -1.0, i * DT, T_ss, DT, P.step_height, L, W, plan, CAP,
                              route, A)
        ps.append(pos.copy())
        vs.append(vel.copy())
    return np.array(ps), np.array(vs), target


def _lift_off_box(start, target, T_ss, A):
    """The reach box the controller gives at lift-off (from rest), through the route's corner."""
    pos = np.array([*start, 0.0])
    corners = crossing_route(pos, np.asarray(target), STANCE, -1.0, L, W)
    return accel_reach_box(pos, np.zeros(3), STANCE, 0.0, T_ss, A, AXIS_CAP, P.min_region_size,
                           corners[0] if len(corners) == 1 else None, L, W)


def _inside(box, target) -> bool:
    return box[0] <= target[0] <= box[1] and box[2] <= target[1] <= box[3]


def _check_limits(ps, vs, A):
    acc = np.abs(np.diff(vs[:, :2], axis=0)) / DT
    assert acc.max() <= _tol(A), (acc.max(), A)
    # the speed cap (the controller's, on the norm; the bounded profile's per axis is CAP / sqrt 2)
    assert np.hypot(*vs[:, :2].T).max() <= CAP + 1e-9
    steps = np.hypot(*np.diff(ps[:, :2], axis=0).T)
    assert steps.max() <= CAP * DT + 1e-9  # position continuous: at most the cap per sample


def _check_apart(ps):
    overlap = (np.abs(ps[:, 0]) < L - 1e-9) & (np.abs(ps[:, 1]) < W - 1e-9)
    assert not overlap.any(), ps[overlap][:3]


def _check_landed(ps, vs, target):
    assert np.allclose(ps[-1, :2], target, atol=1e-6), (ps[-1, :2], target)
    assert np.abs(vs[-1, :2]).max() <= 1e-6


@given(sx=st.floats(-0.3, 0.3), sy=st.floats(-0.3, -W - 0.03), dx=st.floats(-0.45, 0.45),
       dy=st.floats(-0.15, 0.15), T_ss=T_st, A=accel_st)
def test_a_straight_bounded_swing_to_a_reachable_target_stays_under_the_limit_and_lands_at_rest(
        sx, sy, dx, dy, T_ss, A):
    """A step whose straight line clears the stance sole (both feet on their own sides): whenever
    the target lies in the reach box at lift-off, the reference stays under the limit and lands on
    the target at rest."""
    start, target = (sx, sy), (sx + dx, min(sy + dy, -W - 0.03))
    assume(not crossing_route(np.array([*start, 0.0]), np.array(target), STANCE, -1.0, L, W))
    box = _lift_off_box(start, target, T_ss, A)
    ps, vs, _ = _fly(start, target, T_ss, A)
    _check_limits(ps, vs, A)
    if _inside(box, np.subtract(target, STANCE)):
        _check_landed(ps, vs, target)


#: a crossing target in K2 / K3: beyond the toe / heel line (at it, just past it, further), laterally
#: inside the stance band
cross_x = st.one_of(st.sampled_from([L, L + 1e-3, L + CROSSING_CLEARANCE]), st.floats(L, 0.4)).flatmap(
    lambda x: st.sampled_from([x, -x]))


@settings(max_examples=80)
@given(sx=st.floats(-0.35, 0.35), sy=st.one_of(st.sampled_from([-W - CROSSING_CLEARANCE, -0.2]),
                                               st.floats(-0.3, -W - CROSSING_CLEARANCE)),
       tx=cross_x, ty=st.one_of(st.sampled_from([-W + 1e-3, 0.0, W]), st.floats(-W + 1e-3, 0.12)),
       T_ss=T_st, A=accel_st)
def test_a_bounded_crossing_swing_keeps_the_soles_apart_under_the_limit_and_lands_when_reachable(
        sx, sy, tx, ty, T_ss, A):
    """A crossing step from the swing foot's own side, past the toe or heel corner without
    stopping there: the soles never overlap; whenever the target lies in the reach box at lift-off
    (the crossing box: the lateral axis from the corner once x can have passed it), the reference
    stays under the limit and lands on the target at rest. (Soles apart is the hard constraint: a
    target beyond the reach may make the foot stop at the sole's edge faster than the limit.)"""
    start, target = (sx, sy), (tx, ty)
    box = _lift_off_box(start, target, T_ss, A)
    ps, vs, _ = _fly(start, target, T_ss, A)
    _check_apart(ps)
    if _inside(box, target):
        _check_limits(ps, vs, A)
        _check_landed(ps, vs, target)


def test_the_crossing_corner_is_passed_at_speed_with_lower_peaks_than_the_quintics_to_rest():
    """The lead's 0.87x crossing step, in shape: behind-right to in front-inside of the left stance
    sole, 0.7 s single support. The quintics to rest at the corner (A = 0) peak at 16 / 14 m/s^2;
    the bounded swing passes the corner moving (its speed there is not zero) with peaks a third
    lower (measured 10.8 / 7.0 m/s^2; the lateral axis does not swing outward first, which would
    lower them further), and lands on the target."""
    start, target = (-0.2, -0.2), (0.3, -0.08)
    ps0, vs0, _ = _fly(start, target, 0.7, 0.0)
    ps, vs, _ = _fly(start, target, 0.7, 14.0)
    peak0 = np.abs(np.diff(vs0[:, :2], axis=0)).max(axis=0) / DT
    peak = np.abs(np.diff(vs[:, :2], axis=0)).max(axis=0) / DT
    assert (peak0 > 14.0).all() and peak.max() <= 11.0 and peak.max() < 0.7 * peak0.max(), (peak0, peak)
    # where x passes the corner's line, the foot moves in both axes
    i = int(np.argmax(ps[:, 0] >= L + CROSSING_CLEARANCE))
    assert np.abs(vs[i, :2]).min() > 0.2, vs[i]
    _check_apart(ps)
    _check_landed(ps, vs, target)


@given(tx=st.floats(0.05, 0.35), ty=st.floats(-0.35, -0.22), u=st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0, 1)),
       w=st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0, 1)), at=st.sampled_from([0.2, 0.4, 0.6, 0.8]),
       A=accel_st)
def test_a_footstep_moved_mid_swing_within_the_reach_box_is_retargeted_within_the_limit(tx, ty, u, w, at, A):
    """The MPC moves the footstep mid-swing: to any point of the reach box at that instant (from
    the foot's position and velocity; box corners included) the reference re-plans under the limit
    and lands there at rest."""
    T_ss, start = 0.7, (-0.1, -0.2)
    assume(_inside(_lift_off_box(start, (tx, ty), T_ss, A), (tx, ty)))
    k = int(round(at * T_ss / DT))

    def jump(i, pos, vel):
        if i != k:
            return None
        x0, x1, y0, y1 = accel_reach_box(pos, vel, STANCE, i * DT, T_ss, A, AXIS_CAP, 0.0)
        assume(x1 > x0 and y1 > y0)  # else the foot cannot stop in the time left: its stopping point
        new = (x0 + u * (x1 - x0), y0 + w * (y1 - y0))
        assume(new[1] <= -W - 0.03)  # a step on its own side (the crossing box is the other test's)
        return new

    ps, vs, target = _fly(start, (tx, ty), T_ss, A, jump=jump)
    _check_limits(ps, vs, A)
    _check_landed(ps, vs, target)


@given(v=st.one_of(st.sampled_from([0.0, AXIS_CAP, -AXIS_CAP]), st.floats(-AXIS_CAP, AXIS_CAP)),
       T=st.floats(0.02, 0.6), A=accel_st, cap=st.sampled_from([AXIS_CAP, 1.0, math.inf]),
       end=st.sampled_from([0, 1]))
def test_the_reach_interval_is_the_limit_exactly(v, T, A, cap, end):
    """Its ends are reached at rest in T under the limit (and the cap), and 1 mm beyond them is not."""
    v = min(max(v, -cap), cap)
    assume(abs(v) < A * T)  # else the axis cannot stop in T: the interval is its stopping point
    lo, hi = reach_interval(v, T, A, cap)
    d, s = (hi, 1.0) if end else (lo, -1.0)
    p = bang_bang(d, v, 0.0, T, A, cap)
    assert p.peak_accel <= _tol(A) and abs(p.duration - T) <= 1e-9
    assert abs(p.state(T)[0] - d) <= 1e-9 and abs(p.state(T)[1]) <= 1e-9
    assert max(abs(p.state(t)[1]) for t in np.linspace(0.0, T, 50)) <= cap + 1e-9
    assert min_accel(d + s * 1e-3, v, 0.0, T, cap) > A


@given(sx=st.floats(-0.3, 0.3), sy=st.floats(-0.3, -W - 0.03), dx=st.floats(-0.4, 0.4),
       dy=st.floats(-0.12, 0.12), A=accel_st)
def test_route_time_is_the_bounded_swings_shortest_time(sx, sy, dx, dy, A):
    """The timing adaptation's shortest step (issue #12) with the limit: a single support of
    route_time / (1 - H_START) (rounded up to the sample) lands on a straight step's target under
    the limit; 15 % less and it does not get there."""
    start, target = np.array([sx, sy]), np.array([sx + dx, min(sy + dy, -W - 0.03)])
    assume(not crossing_route(start, target, STANCE, -1.0, L, W))
    assume(np.abs(target - start).max() > 0.02)
    t = route_time(start, target, STANCE, -1.0, L, W, "tangent", 100.0, (0.0, 0.0), A, AXIS_CAP)
    assert t == pytest.approx(max(min_time(float(target[a] - start[a]), 0.0, 0.0, A, AXIS_CAP) for a in (0, 1)))
    T_ss = DT * math.ceil(t / (1.0 - H_START) / DT - 1e-9)
    ps, vs, _ = _fly(tuple(start), tuple(target), T_ss, A)
    _check_limits(ps, vs, A)
    _check_landed(ps, vs, target)
    T_short = DT * math.floor(0.85 * t / (1.0 - H_START) / DT)
    ps, vs, _ = _fly(tuple(start), tuple(target), T_short, A)
    assert np.abs(ps[-1, :2] - target).max() > 1e-4


def test_without_a_limit_the_swing_is_the_quintic_bit_for_bit():
    """swing_max_accel = 0 (the default) is the paper's generator: the same floats as a call that
    does not pass it, on a crossing step and a straight one."""
    for start, target in (((-0.2, -0.2), (0.3, -0.08)), ((0.0, -0.2), (0.25, -0.22))):
        pos0 = pos1 = np.array([*start, 0.0])
        vel0 = vel1 = np.zeros(3)
        plan0, plan1 = SwingPlan(), SwingPlan()
        for i in range(70):
            pos0, vel0 = swing_step(pos0, vel0, np.array(target), STANCE, -1.0, i * DT, 0.7, DT, P.step_height, L, W,
                                    plan0, CAP, "tangent")
            pos1, vel1 = swing_step(pos1, vel1, np.array(target), STANCE, -1.0, i * DT, 0.7, DT, P.step_height, L, W,
                                    plan1, CAP, "tangent", 0.0)
            assert (pos0 == pos1).all() and (vel0 == vel1).all()
    assert ISMPCParams().swing_max_accel == 0.0


def test_closed_loop_lip_0_87_push_every_swing_under_the_limit_and_on_its_footstep():
    """The MPC never asks for a footstep the limited swing cannot reach in time: push_recovery at
    0.87x on the ideal LIP, non-convex, with DART's swing (tangent route, 16 m/s^2): it recovers
    with a crossing step, every QP optimal; every sample's swing reference stays under the limit
    (the touch-down sample included: the foot arrives at rest), and every swing ends on the
    footstep the MPC planned for it at its last sample."""
    from cosim.lip_run import run_scenario_lip
    from cosim.master import DART_CROSSING_SWING, DART_SWING_MAX_ACCEL
    from cosim.scenario import load_scenario

    A = DART_SWING_MAX_ACCEL
    r = run_scenario_lip(load_scenario("push_recovery").with_pushes_scaled(0.87), "nonconvex",
                         {"swing_max_accel": A, "crossing_swing": DART_CROSSING_SWING})
    assert r.recovered and r.crossing and r.infeasible_samples == 0
    outs = r.run.outputs
    ref = {"left": lambda o: (o.lfoot_pos_ref, o.lfoot_vel_ref), "right": lambda o: (o.rfoot_pos_ref, o.rfoot_vel_ref)}
    checked = landed = 0
    for prev, o in zip(outs[:-1], outs[1:]):
        for foot in ("left", "right"):
            (_, v0), (_, v1) = ref[foot](prev), ref[foot](o)
            acc = np.abs(np.asarray(v1[:2]) - np.asarray(v0[:2])) / DT
            assert acc.max() <= _tol(A), (o.time, foot, acc)
            checked += 1
        if prev.phase == "single" and o.phase != "single" and len(prev.footsteps):
            swing = "right" if prev.support_foot == "left" else "left"
            p, v = ref[swing](o)
            assert np.allclose(np.asarray(p[:2]), prev.footsteps[0], atol=1e-6), (o.time, p, prev.footsteps[0])
            assert np.abs(np.asarray(v[:2])).max() <= 1e-9
            landed += 1
    assert checked > 1000 and landed >= 8
