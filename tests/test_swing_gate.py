"""The gated corner pass's searches (ismpc_core.swing_gate, issue #17): the exact corner speed (a
crossing search) is at least as gentle as the golden-section search it replaces and a dense grid;
the pass as a whole at least as gentle as the nested golden-section searches; its profiles reach
the corner's line and the target at rest under the limits.

Tolerance on peaks: 1e-9 relative (the searches stop at 1e-10 on their argument); positions
1e-9 m, velocities 1e-9 m/s.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from ismpc_core import ISMPCParams
from ismpc_core.swing import SPEED_CAP_FACTOR, crossing_route
from ismpc_core.swing_gate import Gate, gate_of, gated_profiles, minimax_crossing
from ismpc_core.swing_profile import bang_bang, golden_min
from ismpc_core.swing_route import CROSSING_CLEARANCE

P = ISMPCParams()
L, W = P.foot_length, P.foot_width
AXIS_CAP = SPEED_CAP_FACTOR * P.swing_max_speed / math.sqrt(2.0)  # the bounded swing's cap per axis [m/s]
STANCE = np.zeros(2)

accel_st = st.one_of(st.sampled_from([4.0, 16.0, 30.0]), st.floats(4.0, 30.0))
#: the controller's cap, one that binds on most passes, none
cap_st = st.sampled_from([AXIS_CAP, 0.35, math.inf])
sign_st = st.sampled_from([1.0, -1.0])
#: speeds at and around rest and the caps
speed_st = st.one_of(st.sampled_from([0.0, AXIS_CAP, -AXIS_CAP, 0.35, -0.35]), st.floats(-1.5, 1.5))
#: fractions at and near both ends of an interval
frac_st = st.one_of(st.sampled_from([1e-6, 1e-3, 0.5, 1.0 - 1e-3, 1.0 - 1e-6]), st.floats(1e-6, 1.0 - 1e-6))


def _tol(a: float) -> float:
    return 1e-9 * max(1.0, a) if math.isfinite(a) else math.inf


@st.composite
def gates(draw) -> Gate:
    """A corner pass: the lead axis towards a target beyond the corner's line, the held axis to
    the corner's coordinate (from there or beyond it: ``D1 >= 0``) and on into the band."""
    cap = draw(cap_st)
    s_lead, s_held = draw(sign_st), draw(sign_st)
    d_lead = s_lead * draw(st.one_of(st.sampled_from([0.02, 0.6]), st.floats(0.02, 0.6)))
    D1 = draw(st.one_of(st.sampled_from([0.0, 1e-4]), st.floats(0.0, 0.3)))
    D2 = draw(st.floats(1e-3, 0.3))
    T = draw(st.one_of(st.sampled_from([0.05, 0.49, 0.6]), st.floats(0.02, 0.6)))
    v_lead, v_held = (min(max(draw(speed_st), -cap), cap) for _ in range(2))
    return Gate(d_lead, v_lead, d_lead * draw(frac_st), s_held * D1, s_held * (D1 + D2), v_held, T,
                draw(accel_st), cap)


def _grid_min(f, lo: float, hi: float, n: int = 200) -> float:
    return min(f(x) for x in np.linspace(lo, hi, n))


@given(gate=gates(), frac=frac_st)
def test_the_corner_speed_is_at_least_as_gentle_as_the_golden_section_search(gate, frac):
    """Through the corner's line at any t_c (near 0 and near T included): the chosen speed lies in
    [0, vmax] and its peak is the minimum of max(to the corner, from it) over that interval, up to
    the tolerance: no more than the golden-section search's (20 iterations, as the swing had), a
    201-point grid's, or either end's (at rest, and the fastest)."""
    t_c = frac * gate.T
    peak, v_c = gate.held_cost(t_c)
    vmax = gate.corner_speed_max(t_c)
    assert 0.0 <= v_c <= vmax
    f = lambda v: max(gate.held_terms(t_c, v))  # noqa: E731
    assert peak == f(v_c)
    ref = min(golden_min(f, 0.0, vmax, 20)[1], _grid_min(f, 0.0, vmax, 201), f(0.0), f(vmax))
    assert peak <= ref + _tol(ref), (peak, ref)


@given(gate=gates(), frac=frac_st)
def test_the_held_axis_reaches_the_corner_at_its_speed_and_the_target_at_rest_under_the_limit(gate, frac):
    """Where the chosen corner speed keeps the peak under the limit, the two bang-coast-bang legs
    (to the corner's coordinate at t_c at that speed, then to the target at rest at T) get there in
    time, with the acceleration and the speed under their limits."""
    t_c = frac * gate.T
    peak, v_c = gate.held_cost(t_c)
    assume(peak <= gate.accel)
    A, cap, s = gate.accel, gate.cap, gate.sgn
    legs = (bang_bang(gate.d1, gate.v_held, s * v_c, t_c, A, cap),
            bang_bang(gate.d2 - gate.d1, s * v_c, 0.0, gate.T - t_c, A, cap))
    for leg, dur, d, v_end in zip(legs, (t_c, gate.T - t_c), (gate.d1, gate.d2 - gate.d1), (s * v_c, 0.0)):
        assert leg.duration <= dur + 1e-9 and leg.peak_accel <= A * (1.0 + 1e-9)
        x, v = leg.state(dur)
        assert abs(x - d) <= 1e-9 and abs(v - v_end) <= 1e-9, (x, d, v, v_end)
        assert max(abs(leg.state(t)[1]) for t in np.linspace(0.0, dur, 40)) <= cap + 1e-9


@settings(max_examples=60)
@given(gate=gates())
def test_the_lead_time_is_at_least_as_gentle_as_the_nested_golden_section_searches(gate):
    """The lead axis's time to rest: in [shortest, T], and its cost (the larger of the two axes'
    peaks) no more than the nested golden-section searches' (16 over the lead time, 20 over the
    corner speed, as the swing had), up to the tolerance, wherever that is within twice the limit
    (further beyond it the swing stops at the corner, at the limit, whatever the choice: a held axis
    that must reverse its motion into the band at once, e.g., 1e7 m/s^2 for a line 20 nm ahead)."""
    T_lead, c = gate.best_lead_time()
    assert gate.lead_time_min() <= T_lead <= gate.T
    assert c == gate.cost(T_lead)
    ref = _nested_golden_peak(gate)
    event(f"reference within twice the limit: {ref <= 2.0 * gate.accel}")
    if ref <= 2.0 * gate.accel:
        assert c <= ref + _tol(ref), (c, ref)


def _nested_golden_peak(gate: Gate) -> float:
    """The search the swing had: golden sections over T_lead (16) and, inside, over the corner
    speed (20), on the same terms."""
    def held(t_c: float) -> float:
        if gate.T - t_c <= 1e-9:
            return math.inf
        return golden_min(lambda v: max(gate.held_terms(t_c, v)), 0.0, gate.corner_speed_max(t_c), 20)[1]

    def cost(T_lead: float) -> float:
        p = gate.lead_profile(T_lead)
        t_c = p.time_to(gate.x_line)
        return math.inf if t_c is None else max(p.peak_accel, held(t_c))

    return golden_min(cost, gate.lead_time_min(), gate.T, 16)[1]


#: crossing targets beyond the toe / heel line, laterally inside the stance band (right foot swinging)
cross_x = st.one_of(st.sampled_from([L, L + 1e-3, L + CROSSING_CLEARANCE]), st.floats(L, 0.4)).flatmap(
    lambda x: st.sampled_from([x, -x]))


#: a swing foot's speeds mid-swing (at and around rest, and the cap)
swing_speed_st = st.one_of(st.sampled_from([0.0, 0.35, -0.35, AXIS_CAP]), st.floats(-0.6, 0.6))


@settings(max_examples=80)
@given(sx=st.floats(-0.35, 0.35), sy=st.one_of(st.sampled_from([-W - CROSSING_CLEARANCE, -0.2]),
                                               st.floats(-0.3, -W - CROSSING_CLEARANCE)),
       tx=cross_x, ty=st.one_of(st.sampled_from([-W + 1e-3, 0.0, W]), st.floats(-W + 1e-3, 0.12)),
       vx=swing_speed_st, vy=swing_speed_st, T=st.one_of(st.sampled_from([0.1, 0.49, 0.6]), st.floats(0.3, 0.6)),
       A=st.one_of(st.sampled_from([16.0, 30.0]), st.floats(4.0, 30.0)))
def test_a_gated_crossing_is_at_least_as_gentle_as_the_nested_golden_search_and_lands_at_rest(
        sx, sy, tx, ty, vx, vy, T, A):
    """A crossing step past one corner, from any velocity: the gated profiles stay under the limit;
    wherever the nested golden-section searches found a pass under it, they find one too, whose
    peak is no more than theirs (up to the tolerance), which reaches the target at rest by T and,
    from a held axis at rest or moving outward, keeps it on its outer side until the lead axis has
    passed the corner's line."""
    pos, target = np.array([sx, sy, 0.0]), np.array([tx, ty])
    vel = np.array([min(max(vx, -AXIS_CAP), AXIS_CAP), min(max(vy, -AXIS_CAP), AXIS_CAP), 0.0])
    corners = crossing_route(pos, target, STANCE, -1.0, L, W)
    assume(len(corners) == 1)
    g = gate_of(pos, vel, target, STANCE, corners[0], L, W, T, A, AXIS_CAP)
    assume(g is not None)
    lead, gate = g
    profiles = gated_profiles(pos, vel, target, STANCE, corners[0], L, W, T, A, AXIS_CAP)
    ref = _nested_golden_peak(gate)
    reachable = ref <= A * (1.0 + 1e-9) - _tol(A)
    event(f"within the reach of the nested searches: {reachable}")
    assert profiles is not None or not reachable
    if profiles is not None:  # (beyond the reach: the fastest profiles at the limit, late)
        assert max(p.peak_accel for p in profiles) <= A * (1.0 + 1e-9)
    if not reachable:
        return
    peak = max(p.peak_accel for p in profiles)
    s, h = gate.sgn, 1 - lead
    if profiles[h] != bang_bang(gate.d2, gate.v_held, 0.0, T, A, AXIS_CAP):
        # (the held axis's own profile, taken where it stays outside anyway, is under the limit only)
        assert peak <= ref + _tol(ref), (peak, ref)
    for a in (0, 1):
        x, v = profiles[a].state(T)
        assert abs(x - float(target[a] - pos[a])) <= 1e-9 and abs(v) <= 1e-9, (a, x, v)
        assert profiles[a].duration <= T + 1e-9
    t_c = profiles[lead].time_to(gate.x_line)
    assert t_c is not None
    if s * gate.v_held > 0.0:
        # moving into the band already, its minimum-peak leg to the corner's coordinate may pass it
        # and come back (by 2 mm, as with the nested searches; keep_soles_apart is the last resort)
        return
    for t in np.linspace(0.0, t_c, 30):
        assert s * (profiles[h].state(t)[0] - gate.d1) <= 1e-9, t  # not yet into the band


def test_minimax_crossing_finds_the_crossing_of_a_falling_and_a_rising_term():
    """On [0, 1]: 1 - x^2 against 3 x (crossing at (sqrt(13) - 3) / 2) to the tolerance, and the
    ends where one term dominates the whole interval (an infinite value included)."""
    x, c = minimax_crossing(lambda x: (1.0 - x * x, 3.0 * x), 0.0, 1.0)
    assert abs(x - 0.5 * (math.sqrt(13.0) - 3.0)) <= 1e-9 and abs(c - 3.0 * x) <= 1e-12
    assert minimax_crossing(lambda x: (5.0 - x, x), 0.0, 1.0) == (1.0, 4.0)
    assert minimax_crossing(lambda x: (1.0 - x, 2.0 + x), 0.0, 1.0) == (0.0, 2.0)
    x, c = minimax_crossing(lambda x: (math.inf if x < 0.25 else 1.0 - x, x), 0.0, 1.0)
    assert abs(x - 0.5) <= 1e-9 and abs(c - 0.5) <= 1e-9
