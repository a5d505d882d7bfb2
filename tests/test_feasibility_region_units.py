"""F^k(K) as a set (paper Sect. III-F, Proposition 1; ismpc_core/feasibility.py), on given coefficients.

Claims checked on synthetic ``AxisFeasibility`` data, independently of the MPC:

- F^k(K) = (base_min + c1 K) (+) [0, base_max - base_min] per axis (a Minkowski sum): for a box K
  the rectangle ``[base_min + min c1 K, base_max + max c1 K]``, whatever the sign of ``c1``; for a
  polygon K the polygon, checked point by point against an LP that looks for a footstep in K and
  a ZMP-box offset that produce the DCM;
- F^k is closed ("feasible iff x_u^m <= x_u <= x_u^M"): a DCM on its boundary is in it, and
  ``contains(u, tol)`` accepts exactly the points within ``tol`` of it;
- the margin is the signed distance to the boundary (Sect. IV-C), the same for a rectangle
  whether it is stored as bounds or as a polygon.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import linprog

from ismpc_core import ConvexRegion
from ismpc_core.feasibility import AxisFeasibility, FeasibilityRegion, box_growth_needed, feasibility_region

# a signed distance from a bound: either side, close and farther
signed_eps = st.builds(lambda s, m: s * m, st.sampled_from([-1.0, 1.0]), st.sampled_from([1e-9, 1e-6, 1e-3, 0.02]))
axis_st = st.builds(
    lambda lo, w, c1, g: AxisFeasibility(lo, lo + w, c1, g),
    st.floats(-1.0, 1.0), st.floats(0.01, 0.1), st.floats(-1.0, 1.0).filter(lambda c: abs(c) > 1e-3),
    st.floats(0.5, 1.0),
)
box_st = st.builds(lambda x0, wx, y0, wy: (x0, x0 + wx, y0, y0 + wy),
                   st.floats(-0.3, 0.3), st.floats(0.01, 0.5), st.floats(-0.3, 0.3), st.floats(0.01, 0.2))


def _rect_margin(bounds, u) -> float:
    x0, x1, y0, y1 = bounds
    return min(u[0] - x0, x1 - u[0], u[1] - y0, y1 - u[1])


@given(fx=axis_st, fy=axis_st, k=box_st)
def test_fk_of_a_box_is_the_base_range_plus_c1_times_k_either_sign_of_c1(fx, fy, k):
    """Per axis: x_u ranges over base + c1 Delta_1, Delta_1 in [k0, k1]; its extremes are c1's
    products with the ends of K in the order given by the sign of c1."""
    fk = feasibility_region(fx, fy, ConvexRegion.box(*k, "K1", 1))
    assert fk.is_box
    for f, (k0, k1), (lo, hi) in ((fx, k[:2], fk.bounds[:2]), (fy, k[2:], fk.bounds[2:])):
        ends = sorted([f.c1 * k0, f.c1 * k1])
        assert lo == pytest.approx(f.base_min + ends[0], abs=1e-15)
        assert hi == pytest.approx(f.base_max + ends[1], abs=1e-15)
    none = feasibility_region(fx, fy, None)  # no footstep in the horizon: the base range alone
    assert none.is_box and none.bounds == (fx.base_min, fx.base_max, fy.base_min, fy.base_max)


def _in_minkowski_sum_by_lp(fx: AxisFeasibility, fy: AxisFeasibility, poly: np.ndarray, u: np.ndarray) -> bool:
    """Is u = base_min + c1 Delta + w for some Delta in the polygon (convex weights of its
    vertices) and w in [0, W_x] x [0, W_y]? Decided by an LP (HiGHS)."""
    n = len(poly)
    c1 = np.array([fx.c1, fy.c1])
    base = np.array([fx.base_min, fy.base_min])
    W = np.array([fx.base_max - fx.base_min, fy.base_max - fy.base_min])
    # variables: lambda (n), w (2); c1 * (lambda @ poly) + w = u - base, sum lambda = 1
    A_eq = np.zeros((3, n + 2))
    A_eq[:2, :n] = (poly * c1).T
    A_eq[0, n], A_eq[1, n + 1] = 1.0, 1.0
    A_eq[2, :n] = 1.0
    b_eq = np.array([*(u - base), 1.0])
    bounds = [(0.0, None)] * n + [(0.0, W[0]), (0.0, W[1])]
    r = linprog(np.zeros(n + 2), A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
    return r.status == 0


@given(fx=axis_st, fy=axis_st, cut=st.floats(0.2, 0.8), vertex=st.integers(0, 20), eps=signed_eps)
def test_fk_of_a_polygon_is_the_minkowski_sum(fx, fy, cut, vertex, eps):
    """K a box with one corner cut off (x and y coupled through the first footstep). Points are
    taken at a vertex of F^k moved by eps along the outward bisector: in F^k iff eps <= 0."""
    if abs(eps) < 1e-6:  # the LP's tolerances are ~1e-9
        eps = 1e-6 if eps > 0 else -1e-6
    x0, x1, y0, y1 = -0.1, 0.2, -0.28, -0.12
    poly = np.array([[x0, y0], [x1, y0], [x1, y0 + cut * (y1 - y0)], [x0 + cut * (x1 - x0), y1], [x0, y1]])
    fk = feasibility_region(fx, fy, ConvexRegion(poly, "piece", 1))
    assert not fk.is_box
    v = fk.vertices
    i = vertex % len(v)
    n_prev, n_next = v[i] - v[i - 1], v[(i + 1) % len(v)] - v[i]
    out = np.array([n_prev[1], -n_prev[0]]) / np.linalg.norm(n_prev) + np.array([n_next[1], -n_next[0]]) / np.linalg.norm(n_next)
    u = v[i] + eps * out / np.linalg.norm(out)
    assert _in_minkowski_sum_by_lp(fx, fy, poly, u) == (eps < 0)
    assert (fk.margin(u) > 0) == (eps < 0)
    assert fk.bounds == (v[:, 0].min(), v[:, 0].max(), v[:, 1].min(), v[:, 1].max())


@given(b=box_st, side=st.integers(0, 3), eps=signed_eps, tol=st.sampled_from([0.0, 1e-6, 1e-3]),
       along=st.floats(0.1, 0.9))
def test_fk_is_closed_and_contains_accepts_points_within_tol(b, side, eps, tol, along):
    """A DCM exactly on the boundary is in F^k (the inequalities of Prop. 1 are not strict); with a
    tolerance, points up to ``tol`` outside are accepted and farther ones are not. Sampled at the
    boundary and at tol + eps outside, on each of the four sides; the same for the polygon form."""
    x0, x1, y0, y1 = b
    on = [np.array([x0, y0 + along * (y1 - y0)]), np.array([x1, y0 + along * (y1 - y0)]),
          np.array([x0 + along * (x1 - x0), y0]), np.array([x0 + along * (x1 - x0), y1])][side]
    outward = [np.array([-1.0, 0.0]), np.array([1.0, 0.0]), np.array([0.0, -1.0]), np.array([0.0, 1.0])][side]
    box = FeasibilityRegion(b, True)
    poly = FeasibilityRegion(b, False, np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
    for fk in (box, poly):
        assert fk.contains(on)  # closed: the boundary belongs to F^k
        assert fk.margin(on) == pytest.approx(0.0, abs=1e-15)
        d = tol + eps
        if d < 0:
            continue  # inside: covered below
        u = on + d * outward
        assert fk.margin(u) == pytest.approx(-d, abs=1e-12)
        assert fk.contains(u, tol) == (eps < 0)
    inner = on - 0.25 * min(x1 - x0, y1 - y0) * outward  # inside, a quarter of the width from that side
    assert box.contains(inner) and poly.contains(inner)


@given(b=box_st, u=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)))
def test_margin_is_the_signed_distance_to_the_boundary_of_the_rectangle(b, u):
    """Sect. IV-C's min distance to the boundary (> 0 inside, < 0 outside): computed here from the
    bounds; the same for the rectangle stored as bounds and as its CCW polygon (``vertices``)."""
    u = np.array(u)
    box = FeasibilityRegion(b, True)
    want = _rect_margin(b, u)
    assert box.margin(u) == want
    as_poly = FeasibilityRegion(b, False, box.vertices)
    assert as_poly.margin(u) == pytest.approx(want, abs=1e-12)


@given(b=box_st, gx=st.floats(0.5, 1.0), gy=st.floats(0.5, 1.0), side=st.integers(0, 3), eps=signed_eps,
       along=st.floats(0.1, 0.9))
def test_box_growth_needed_for_a_rectangle_is_the_distance_outside_over_the_gain(b, gx, gy, side, eps, along):
    """Widening the ZMP box by e_a widens a rectangular F^k by e_a g_a on each side, the axes
    independently: the growth needed is (distance outside along a) / g_a, zero inside. Sampled at
    each of the four sides +- eps (inside: no growth), and at a corner outside both ways."""
    x0, x1, y0, y1 = b
    fk = FeasibilityRegion(b, True)
    fx, fy = AxisFeasibility(0.0, 0.0, 0.0, gx), AxisFeasibility(0.0, 0.0, 0.0, gy)
    on = [np.array([x0, y0 + along * (y1 - y0)]), np.array([x1, y0 + along * (y1 - y0)]),
          np.array([x0 + along * (x1 - x0), y0]), np.array([x0 + along * (x1 - x0), y1])][side]
    outward = [np.array([-1.0, 0.0]), np.array([1.0, 0.0]), np.array([0.0, -1.0]), np.array([0.0, 1.0])][side]
    e = box_growth_needed(fk, fx, fy, on + eps * outward, (0.05, 0.05))
    want = np.abs(outward) * max(eps, 0.0) / np.array([gx, gy])
    assert np.allclose(e, want, rtol=1e-9, atol=1e-15)
    corner = np.array([x1, y1]) + abs(eps) * np.array([1.0, 2.0])
    e = box_growth_needed(fk, fx, fy, corner, (0.05, 0.05))
    assert np.allclose(e, abs(eps) * np.array([1.0 / gx, 2.0 / gy]), rtol=1e-9, atol=1e-15)
