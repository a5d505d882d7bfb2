"""The swing's float paths (issue #17's speed-up, bit-identical): the crossing geometry and the
reach boxes computed on Python floats give the bits the numpy formulas give, at and around the
stance sole's edges (where a comparison flips) and for legs parallel to an axis (a zero
direction component)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ismpc_core import ISMPCParams
from ismpc_core.swing_route import _sweeps, crossing_corner, crossing_route

P = ISMPCParams()
L, W = P.foot_length, P.foot_width


def _sweeps_oracle(p, q, s, foot_length, foot_width) -> bool:
    """The Liang-Barsky clip of :func:`ismpc_core.swing_route.sweeps_stance_sole` on numpy float64
    scalars, axis by axis in a loop with the builtin min/max (the form the unrolled float path
    replaced)."""
    p, q, s = (np.asarray(x, dtype=float) for x in (p, q, s))
    rel, d = p - s, q - p
    half = [foot_length - 1e-9, foot_width - 1e-9]
    t = rel + d
    if abs(t[0]) < half[0] and abs(t[1]) < half[1]:
        half = [abs(t[0]), abs(t[1])]
    t0, t1 = 0.0, 1.0
    for a in (0, 1):
        if d[a] == 0.0:
            if abs(rel[a]) >= half[a]:
                return False
            continue
        ta, tb = (-half[a] - rel[a]) / d[a], (half[a] - rel[a]) / d[a]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        if t0 >= t1:
            return False
    return True


# coordinates relative to the stance sole at and around its edges (and the inflated corners'),
# a few ulps and micrometres off them, and inside / far outside
_EDGES = [0.0, L, W, L + 0.02, W + 0.02, L - 1e-9, W - 1e-9]
_NEAR = st.sampled_from(_EDGES).flatmap(
    lambda e: st.sampled_from([-1.0, 1.0]).flatmap(
        lambda sgn: st.sampled_from([0.0, 1e-15, -1e-15, 1e-9, -1e-9, 1e-6, -1e-6, 0.01, -0.03]).map(
            lambda off: sgn * e + off)))
_COORD = st.one_of(_NEAR, st.floats(-0.6, 0.6, allow_nan=False))
# ... and non-finite coordinates (a NaN must give the loop's verdict too, not a different one)
_COORD_NAN = st.one_of(_COORD, st.sampled_from([math.nan, math.inf, -math.inf]))


@pytest.mark.parametrize("s", [(0.0, math.nan), (math.nan, 0.0), (math.nan, math.nan)])
def test_the_unrolled_sweep_test_gives_the_loops_verdict_on_a_nan_stance(s):
    # legs along x then y with finite ends: a NaN offset on an axis the leg does not move along
    for p, q in (((0.3, 0.0), (-0.3, 0.0)), ((0.0, 0.3), (0.0, -0.3)), ((0.3, 0.05), (-0.3, -0.05))):
        assert _sweeps(*p, *q, *s, L, W) == _sweeps_oracle(p, q, s, L, W)


@settings(max_examples=400, deadline=None)
@given(px=_COORD, py=_COORD_NAN, qx=_COORD, qy=_COORD_NAN, sx=st.sampled_from([0.0, 0.3, -0.1125]),
       sy=st.sampled_from([0.0, 0.1016, -0.08]), same_x=st.booleans(), same_y=st.booleans())
def test_the_unrolled_sweep_test_gives_the_loops_verdict(px, py, qx, qy, sx, sy, same_x, same_y):
    qx, qy = (px if same_x else qx), (py if same_y else qy)  # legs along an axis: d = 0 on it
    p, q = (px + sx, py + sy), (qx + sx, qy + sy)
    with np.errstate(invalid="ignore"):  # inf - inf in the numpy oracle: a NaN is what it should give
        assert _sweeps(*p, *q, sx, sy, L, W) == _sweeps_oracle(p, q, (sx, sy), L, W)


@settings(max_examples=400, deadline=None)
@given(px=_COORD, py=_COORD, qx=_COORD, qy=_COORD, side=st.sampled_from([1.0, -1.0]),
       sx=st.sampled_from([0.0, 0.3, -0.1125]), sy=st.sampled_from([0.0, 0.1016]))
def test_the_route_on_floats_is_the_route_on_arrays(px, py, qx, qy, side, sx, sy):
    """crossing_route converts once; its corner is crossing_corner's (numpy) to the bit, and the
    same route comes out of arrays, numpy scalars and Python floats."""
    stance = np.array([sx, sy])
    pos, target = np.array([px + sx, py + sy, 0.05]), np.array([qx + sx, qy + sy])
    route = crossing_route(pos, target, stance, side, L, W)
    as_floats = crossing_route((float(pos[0]), float(pos[1])), (float(target[0]), float(target[1])),
                               (sx, sy), side, L, W)
    as_scalars = crossing_route(pos, (target[0], target[1]), stance, side, L, W)
    assert route == as_floats == as_scalars
    assert all(type(c) is float for corner in route for c in corner)
    corner = crossing_corner(target, stance, side, L, W)
    if (route and not _sweeps_oracle(pos[:2], corner, stance, L, W)
            and not _sweeps_oracle(corner, target, stance, L, W)):  # the crossing corner's case
        assert len(route) == 1 and np.array(route[0]).tobytes() == np.array(corner).tobytes()


# values where min/max of two floats can differ in form: signed zeros, ties, infinities, NaN
_SPECIAL = st.sampled_from([0.0, -0.0, 1.0, -1.0, 2.5, -2.5, 1e-300, -1e-300, float("inf"), float("-inf"),
                            float("nan")])
_ANY = st.one_of(_SPECIAL, st.floats(allow_nan=True, allow_infinity=True))


def _same(a: float, b: float) -> bool:
    """The same float to the bit (NaN equals NaN; +0.0 differs from -0.0)."""
    return np.array(a).tobytes() == np.array(b).tobytes()


@settings(max_examples=300, deadline=None)
@given(v=_ANY, cap=st.one_of(_SPECIAL, st.floats(0.0, 10.0)))
def test_the_clip_on_comparisons_is_the_builtins_clip(v, cap):
    from ismpc_core.swing_profile import _clip

    assert _same(_clip(v, cap), min(max(v, -cap), cap))


@settings(max_examples=300, deadline=None)
@given(segments=st.lists(st.tuples(st.one_of(_SPECIAL, st.floats(-1.0, 1.0)), _ANY), max_size=4))
def test_the_peak_acceleration_loop_is_the_max_of_the_generator(segments):
    from ismpc_core.swing_profile import Profile

    p = Profile(0.0, tuple(segments))
    assert _same(p.peak_accel, max((abs(a) for t, a in segments if t > 0.0), default=0.0))


@settings(max_examples=300, deadline=None)
@given(a=st.one_of(_SPECIAL, st.floats(-50.0, 50.0)), b=st.one_of(_SPECIAL, st.floats(-5.0, 5.0)),
       c=st.one_of(_SPECIAL, st.floats(-1.0, 0.0)), upper=st.one_of(_SPECIAL, st.floats(0.0, 2.0)))
def test_the_first_root_without_sorted_is_the_sorted_one(a, b, c, upper):
    """_first_root's two roots in order by one comparison, as sorted() orders them (its stable
    order on ties and NaN)."""
    import math

    from ismpc_core.swing_profile import _first_root

    def oracle(a, b, c, upper):
        if c >= 0.0:
            return 0.0
        if abs(a) < 1e-15:
            if b <= 0.0:
                return None
            h = -c / b
            return h if h <= upper else None
        disc = b * b - 4.0 * a * c
        if disc < 0.0:
            return None
        r = math.sqrt(disc)
        for h in sorted(((-b - r) / (2.0 * a), (-b + r) / (2.0 * a))):
            if 0.0 <= h <= upper:
                return h
        return None

    try:
        want = oracle(a, b, c, upper)
    except (ValueError, ZeroDivisionError, OverflowError) as exc:  # the same inputs fail alike
        with pytest.raises(type(exc)):
            _first_root(a, b, c, upper)
        return
    got = _first_root(a, b, c, upper)
    assert (got is None and want is None) or (got is not None and want is not None and _same(got, want))
