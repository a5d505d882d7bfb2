"""The swing of a shortened step (docs/timing.md): re-timed from its phase, routed the shortest
way around the stance sole, with a reach model that matches the route."""

from __future__ import annotations

import copy

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from ismpc_core import ISMPCParams
from ismpc_core.swing import (CROSSING_CLEARANCE, H_START, SwingPlan, crossing_corner, crossing_reach_box,
                              route_time, swing_step)
from ismpc_core.timing import retimed_swing_clock

P = ISMPCParams()
DT = P.sampling_time
L, W = P.foot_length, P.foot_width


def _fly(start, target, stance, route, T_ss=0.7, cap=np.inf, side=-1.0):
    pos, vel, plan = np.array([*start, 0.0]), np.zeros(3), SwingPlan()
    traj = [pos.copy()]
    for i in range(int(round(T_ss / DT))):
        pos, vel = swing_step(pos, vel, np.asarray(target), np.asarray(stance), side, i * DT, T_ss, DT,
                              P.step_height, L, W, plan, cap, route)
        traj.append(pos.copy())
    return np.array(traj)


crossing_st = dict(
    sx=st.floats(-0.25, 0.05), sy=st.floats(-0.3, -0.17),  # right swing foot, behind-right of the stance
    tx=st.floats(0.25, 0.35), ty=st.floats(-0.1, 0.1),  # into K2
    T_ss=st.sampled_from([0.3, 0.45, 0.7]),
)


@given(**crossing_st)
def test_the_tangent_route_never_sweeps_the_swing_sole_over_the_stance_sole(sx, sy, tx, ty, T_ss):
    traj = _fly((sx, sy), (tx, ty), (0.0, 0.0), "tangent", T_ss)
    assert np.allclose(traj[-1, :2], (tx, ty)) and traj[-1, 2] == 0.0  # lands on the target
    # the two soles (L x W each) overlap iff |dx| < L and |dy| < W; the target is at K2's edge (dx >= L)
    overlap = (np.abs(traj[:, 0]) < L - 1e-9) & (np.abs(traj[:, 1]) < W - 1e-9)
    assert not overlap.any(), traj[overlap][:3]


@given(**crossing_st)
def test_the_tangent_route_is_no_longer_and_no_harsher_than_the_detour(sx, sy, tx, ty, T_ss):
    def length(tr):
        return float(np.sum(np.hypot(*np.diff(tr[:, :2], axis=0).T)))

    def peak_acceleration(tr):
        v = np.diff(tr[:, :2], axis=0) / DT
        return float(np.max(np.hypot(*(np.diff(v, axis=0) / DT).T)))

    tangent = _fly((sx, sy), (tx, ty), (0.0, 0.0), "tangent", T_ss)
    around = _fly((sx, sy), (tx, ty), (0.0, 0.0), "around", T_ss)
    direct = float(np.hypot(tx - sx, ty - sy))
    # the tangent route keeps CROSSING_CLEARANCE from the sole's corner, the detour does not
    assert direct - 1e-9 <= length(tangent) <= length(around) + 2.0 * CROSSING_CLEARANCE
    assert peak_acceleration(tangent) <= peak_acceleration(around) + 1.0


def test_from_behind_the_tangent_route_is_close_to_the_shortest_path():
    """The paper's crossing after the push: the right foot from behind-right into K2 (0.5 m ahead).
    The shortest path keeping the clearance goes through the inflated sole's toe corner."""
    def length(route):
        tr = _fly((-0.2, -0.2), (0.3, 0.08), (0.0, 0.0), route, 0.45)
        return float(np.sum(np.hypot(*np.diff(tr[:, :2], axis=0).T)))

    corner = np.array(crossing_corner(np.array([0.3, 0.08]), np.zeros(2), -1.0, L, W))
    shortest = float(np.linalg.norm(corner - [-0.2, -0.2]) + np.linalg.norm([0.3, 0.08] - corner))
    assert length("tangent") <= 1.03 * shortest < length("around")


@given(**crossing_st, phase=st.floats(0.0, 0.9), left=st.floats(0.05, 0.6), v=st.floats(0.5, 4.0))
def test_the_crossing_reach_box_is_the_route_time_bound(sx, sy, tx, ty, T_ss, phase, left, v):
    """A point of the box around the corner that crossing_reach_box gives is reachable along the
    tangent route in the horizontal time left (route_time), and a point just outside is not."""
    pos, stance, side = np.array([sx, sy]), np.zeros(2), -1.0
    corner = crossing_corner(np.array([tx, ty]), stance, side, L, W)
    e, T = retimed_swing_clock(phase, left)
    x0, x1, y0, y1 = crossing_reach_box(pos, stance, corner, e, T, v, 0.0)
    horizontal = T - max(e, H_START * T)
    if max(abs(corner[0] - sx), abs(corner[1] - sy)) >= v * horizontal:
        assert x1 - x0 <= 1e-8  # the corner itself is out of reach: only the box's floor is left
        return
    for q, inside in (((x1, 0.5 * (y0 + y1)), True), ((x1 + 1e-3, 0.5 * (y0 + y1)), False)):
        t = (max(abs(corner[0] - sx), abs(corner[1] - sy)) + max(abs(q[0] - corner[0]), abs(q[1] - corner[1]))) / v
        assert (t <= horizontal + 1e-9) == inside
    assert abs(route_time(pos, np.array(corner) + [0.0, -CROSSING_CLEARANCE], stance, side, L, W, "direct", v)
               - max(abs(corner[0] - sx), abs(corner[1] - CROSSING_CLEARANCE - sy)) / v) < 1e-12


@given(phase=st.floats(0.0, 0.95), left=st.floats(0.01, 1.0))
def test_a_retimed_swing_keeps_its_phase_and_lands_after_the_time_left(phase, left):
    e, T = retimed_swing_clock(phase, left)
    assert abs(e / T - phase) < 1e-12 and abs((T - e) - left) < 1e-12


def test_a_shortened_step_keeps_the_swing_continuous():
    """Shortening mid-swing changes the swing's speed, not where it is: the feet references stay
    continuous across the re-timing (the vertical bump keeps its phase), and the foot lands at the
    new touch-down."""
    from helpers import box_centre, mpc_at

    mpc = mpc_at(P.replace(timing_adaptation=True), 425, mode="nonconvex")
    c = box_centre(mpc)
    com, vel = [c[0], c[1], P.com_height], [0.0, 0.0, 0.0]
    ref = copy.deepcopy(mpc)
    a = ref.step(com, vel, c)  # planned timing
    it = mpc.prepare(com, vel, c)
    mpc._shorten(it, 0.15)
    b = mpc.step(com, vel, c)
    for o in (a, b):
        assert o.time == 4.25
    swing = "right" if a.support_foot == "left" else "left"
    pa, pb = (getattr(o, f"{swing[0]}foot_pos_ref") for o in (a, b))
    assert np.linalg.norm(pa - pb) < 0.02  # one sample of a faster swing, not a jump
    assert b.timing_adapted and abs(b.touchdown_time - (a.touchdown_time - 0.15)) < 1e-9
    while mpc.state.k * P.sampling_time < b.touchdown_time - 1e-9:
        o = mpc.step(com, vel, c)
    assert getattr(o, f"{swing[0]}foot_pos_ref")[2] == 0.0 and o.time + P.sampling_time >= b.touchdown_time - 1e-9
