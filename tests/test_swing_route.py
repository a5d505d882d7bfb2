"""The tangent crossing route (ismpc_core.swing.crossing_route, issue #17): a swing reference the
robot can follow. It keeps the soles apart and moves continuously (no sample moves the foot
further than the speed cap allows, the velocity stays under it, the acceleration bounded), also
on the step after a crossing step, when the swing foot starts on the far side of the stance
sole (legs crossed), and for targets at and around the stance band's edge."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from ismpc_core import ISMPCParams
from ismpc_core.controller import SPEED_CAP_FACTOR
from ismpc_core.swing import H_START, SwingPlan, crossing_route, route_time, swing_step

P = ISMPCParams()
DT = P.sampling_time
L, W = P.foot_length, P.foot_width
CAP = SPEED_CAP_FACTOR * P.swing_max_speed  # the controller's speed cap [m/s]
#: the route's acceleration bound [m/s^2]: the velocity never reverses at the speed cap in one
#: sample (2 CAP / DT). Stopping from the cap in one sample is CAP / DT (375 m/s^2); the sharpest
#: the tangent route turns at a corner while capped, at 0.3-0.45 s single supports, measured 602
#: m/s^2 in 9000 random swings of these families (the around route in DART: up to 376 m/s^2).
ACC_BOUND = 1.75 * CAP / DT
#: with the time the timing model gives it (route_time), the route is not capped: measured up to
#: 148 m/s^2 in 3000 swings
ACC_BOUND_ROUTE_TIME = 0.5 * CAP / DT


def _fly(start, target, T_ss, side=-1.0):
    """Positions (n+1, 3) and velocities (n+1, 3) of a swing of the right foot (side -1) around
    the stance sole at the origin."""
    pos, vel, plan = np.array([*start, 0.0]), np.zeros(3), SwingPlan()
    ps, vs = [pos.copy()], [vel.copy()]
    for i in range(int(round(T_ss / DT))):
        pos, vel = swing_step(pos, vel, np.asarray(target), np.zeros(2), side, i * DT, T_ss, DT, P.step_height,
                              L, W, plan, CAP, "tangent")
        ps.append(pos.copy())
        vs.append(vel.copy())
    return np.array(ps), np.array(vs)


def _check(start, target, T_ss, acc_bound=ACC_BOUND):
    ps, vs = _fly(start, target, T_ss)
    overlap = (np.abs(ps[:, 0]) < L - 1e-9) & (np.abs(ps[:, 1]) < W - 1e-9)
    assert not overlap.any(), ps[overlap][:3]
    steps = np.hypot(*np.diff(ps[:, :2], axis=0).T)
    assert steps.max() <= CAP * DT + 1e-9, steps.max()
    assert np.hypot(*vs[:, :2].T).max() <= CAP + 1e-9
    acc = np.hypot(*np.diff(vs[:, :2], axis=0).T) / DT
    assert acc.max() <= acc_bound, acc.max()
    return ps


#: a longitudinal distance from the stance centre at which the soles clear each other, at and
#: just beyond the sole's length (the toe / heel line) and further out
clear_x = st.one_of(st.sampled_from([L, L + 1e-3, L + 0.02]), st.floats(L, 0.35)).flatmap(
    lambda x: st.sampled_from([x, -x]))
#: a lateral offset of the swing foot's target beyond the stance band's edge (at it, just past it)
edge_y = st.one_of(st.sampled_from([-W, -W - 1e-3, -W - 0.02]), st.floats(-W - 0.1, -W))
T_st = st.sampled_from([0.3, 0.45, 0.7])


@given(sx=clear_x, sy=st.one_of(st.sampled_from([0.0, W - 1e-3, W]), st.floats(-0.02, W)),
       tx=st.floats(-0.35, 0.35), ty=edge_y, T_ss=T_st)
def test_after_a_crossing_step_the_swing_goes_back_around_the_stance_sole(sx, sy, tx, ty, T_ss):
    """The right foot starts on the left of the left stance sole (it crossed last step), behind or
    in front of it; its target is back on the right, at or beyond the band's edge."""
    ps = _check((sx, sy), (tx, ty), T_ss)
    if T_ss >= 0.7:  # with the time to go around, it lands on the target
        assert np.allclose(ps[-1, :2], (tx, ty), atol=1e-9)


@given(sx=st.floats(-0.35, -L), sy=st.one_of(st.sampled_from([-W, -W + 1e-3, -W - 1e-3]), st.floats(-W - 0.05, -W + 0.06)),
       tx=st.floats(L, 0.35), ty=st.floats(-0.1, 0.1), T_ss=T_st)
def test_a_crossing_step_from_the_band_edge_keeps_the_soles_apart_and_continuous(sx, sy, tx, ty, T_ss):
    """The right foot starts behind the stance sole, at and around the band's edge (partly inside
    it: the straight line to the toe corner would cut the sole); its target is in front, in K2."""
    ps = _check((sx, sy), (tx, ty), T_ss)
    if T_ss >= 0.7:
        assert np.allclose(ps[-1, :2], (tx, ty), atol=1e-9)


@given(sx=clear_x, sy=st.floats(-0.02, W), tx=clear_x, ty=st.floats(-W - 0.02, -W + 0.04), T_ss=T_st)
def test_targets_at_the_band_edge_on_either_end(sx, sy, tx, ty, T_ss):
    """From the far side to a target at the toe / heel line, laterally at or just inside the band."""
    _check((sx, sy), (tx, ty), T_ss)


@given(sx=clear_x, sy=st.floats(-0.02, W), tx=st.floats(-0.35, 0.35), ty=edge_y, slack=st.sampled_from([1.0, 1.3]))
def test_a_swing_as_short_as_route_time_lands_on_its_target(sx, sy, tx, ty, slack):
    """The timing adaptation's shortest step: a swing whose horizontal motion lasts route_time
    (the single support route_time / (1 - H_START), as the timing search models it) flies the
    tangent route, through every corner of crossing_route, without being speed-capped (its
    acceleration stays under ACC_BOUND_ROUTE_TIME), and lands on the target; route_time
    counts those corners' legs, never less than the straight line."""
    pos, target = np.array([sx, sy]), np.array([tx, ty])
    t = route_time(pos, target, np.zeros(2), -1.0, L, W, "tangent", P.swing_max_speed)
    corners = crossing_route(pos, target, np.zeros(2), -1.0, L, W)
    pts = [tuple(pos), *corners, tuple(target)]
    legs = sum(max(abs(b[0] - a[0]), abs(b[1] - a[1])) for a, b in zip(pts, pts[1:]))
    assert abs(t - legs / P.swing_max_speed) < 1e-12
    assert t >= route_time(pos, target, np.zeros(2), -1.0, L, W, "direct", P.swing_max_speed) - 1e-12
    T_ss = max(DT * np.ceil(slack * t / (1.0 - H_START) / DT), 0.1)
    ps = _check((sx, sy), (tx, ty), T_ss, ACC_BOUND_ROUTE_TIME)
    assert np.allclose(ps[-1, :2], target, atol=1e-6)


@given(tx=st.one_of(st.sampled_from([L - 1e-3, L - 0.05]), st.floats(0.15, L)),
       ty=st.one_of(st.sampled_from([-W + 1e-3, -W + 0.03]), st.floats(-W, -0.09)),
       ex=st.floats(-2e-3, 2e-3), ey=st.floats(-2e-3, 2e-3), phase=st.sampled_from([0.0, 0.5, 0.9, 0.97]))
def test_a_target_overlapping_the_stance_sole_is_approached_without_a_detour(tx, ty, ex, ey, phase):
    """A footstep at the region's edge overlaps the stance sole a little; the foot a few mm from it,
    on either side (the MPC nudges the footstep late in the swing, outwards too: the foot is then
    deeper in the stance sole than its target), goes straight there: no excursion around the
    sole's corner (DART, standard 0.85x: 4.6 cm and back at the speed cap), and once it moves
    horizontally never deeper into the stance sole than the target on either axis."""
    target = np.array([tx, ty])
    start = target + [ex, ey]
    T_ss = 0.5
    pos, vel, plan = np.array([*start, 0.0]), np.zeros(3), SwingPlan()
    ps = [pos.copy()]
    for i in range(int(round(phase * T_ss / DT)), int(round(T_ss / DT))):
        pos, vel = swing_step(pos, vel, target, np.zeros(2), -1.0, i * DT, T_ss, DT, P.step_height, L, W, plan, CAP,
                              "tangent")
        ps.append(pos.copy())
    ps = np.array(ps)
    assert np.hypot(*(ps[:, :2] - target).T).max() <= np.hypot(ex, ey) + 1e-3 + 1e-9
    deeper = (np.abs(ps[:, 0]) < abs(tx) - 1e-9) & (np.abs(ps[:, 1]) < abs(ty) - 1e-9)
    i0 = int(round(phase * T_ss / DT))
    # it lifts in place until H_START; ps[j] is the position after sample i0 + j - 1 (ps[0]: the start)
    moving = (i0 + np.arange(len(ps))) * DT > H_START * T_ss + 0.5 * DT
    moving[0] = False
    assert not (deeper & moving).any(), ps[deeper & moving][:3]
