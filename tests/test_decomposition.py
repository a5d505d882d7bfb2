"""Tests of the kinematic-admissible-region decomposition (paper Sect. IV-A, IV-D, IV-E).

The invariants are checked against an independent reference: the area of
K minus the inflated obstacles is computed by coordinate compression (exact for
unions of axis-aligned boxes), and membership by direct interval tests.
Set ISMPC_THOROUGH=1 for 20x more hypothesis examples.
"""

from __future__ import annotations

import math
import os
import timeit

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ismpc_core import decomposition as dec
from ismpc_core.decomposition import (
    Obstacle,
    canonical_to_support_frame,
    crossing_rects,
    crossing_regions,
    decompose,
    decompose_for_support,
    inflate_rect,
    kbar,
    kbar_rect,
    obstacles_to_canonical_frame,
    regions_to_world,
    subtract_rect,
)
from ismpc_core.params import ISMPCParams
from ismpc_core.regions import ConvexRegion

_SCALE = 20 if os.environ.get("ISMPC_THOROUGH") == "1" else 1


def examples(n: int) -> settings:
    return settings(
        max_examples=n * _SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=_SCALE == 1
    )


PAPER = ISMPCParams()
EXACT = PAPER.replace(min_region_size=1e-9)  # (almost) nothing dropped: exact set identities


# ---------------------------------------------------------------------------
# Independent reference geometry
# ---------------------------------------------------------------------------
def base_rects(params: ISMPCParams, crossing: bool) -> list[tuple[str, tuple[float, float, float, float]]]:
    ell, hx, hy = params.lateral_displacement, params.kar_x / 2, params.kar_y / 2
    out = [("K1", (-hx, hx, -ell - hy, -ell + hy))]
    if crossing:
        k2, k3 = crossing_rects(params)
        out += [("K2", k2), ("K3", k3)]
    return out


def inflated(params: ISMPCParams, rects, inflate: bool):
    if not inflate:
        return list(rects)
    mx = params.foot_length / 2 + params.obstacle_margin
    my = params.foot_width / 2 + params.obstacle_margin
    return [(a - mx, b + mx, c - my, d + my) for a, b, c, d in rects]


def inside(rect, p, eps: float) -> bool:
    """p in rect shrunk by eps (eps > 0: strictly inside; eps < 0: in a grown rect)."""
    return rect[0] + eps < p[0] < rect[1] - eps and rect[2] + eps < p[1] < rect[3] - eps


def reference_area(base, holes) -> float:
    xs = sorted({v for r in base + holes for v in r[:2]})
    ys = sorted({v for r in base + holes for v in r[2:]})
    area = 0.0
    for x0, x1 in zip(xs, xs[1:]):
        for y0, y1 in zip(ys, ys[1:]):
            c = ((x0 + x1) / 2, (y0 + y1) / 2)
            if any(inside(b, c, 0.0) for b in base) and not any(inside(h, c, 0.0) for h in holes):
                area += (x1 - x0) * (y1 - y0)
    return area


def overlap_1d(a0, a1, b0, b1) -> float:
    return max(0.0, min(a1, b1) - max(a0, b0))


def overlap_area(a, b) -> float:
    return overlap_1d(a[0], a[1], b[0], b[1]) * overlap_1d(a[2], a[3], b[2], b[3])


def rect_within(a, b, tol: float = 1e-12) -> bool:
    return a[0] >= b[0] - tol and a[1] <= b[1] + tol and a[2] >= b[2] - tol and a[3] <= b[3] + tol


# ---------------------------------------------------------------------------
# Strategies: obstacles around K, including the cases the paper omits
# ---------------------------------------------------------------------------
K1 = kbar_rect(PAPER)
K2, K3 = crossing_rects(PAPER)


def _rect_from(cx, cy, sx, sy):
    return (cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2)


size = st.floats(0.002, 0.6)
random_rect = st.builds(_rect_from, st.floats(-0.6, 0.6), st.floats(-0.5, 0.3), size, size)
covering_k1 = st.builds(
    lambda a, b, c, d: (K1[0] - a, K1[1] + b, K1[2] - c, K1[3] + d), *[st.floats(0.0, 0.1)] * 4
)
small = st.floats(0.002, 0.15)
inside_k1 = st.builds(_rect_from, st.floats(K1[0], K1[1]), st.floats(K1[2], K1[3]), small, small)
on_k1_corner = st.builds(
    _rect_from, st.sampled_from([K1[0], K1[1]]), st.sampled_from([K1[2], K1[3]]), small, small
)
on_k1_k2_border = st.builds(_rect_from, st.sampled_from([K1[1], K2[0], K3[1]]), st.floats(-0.3, 0.1), small, small)
outside_k = st.builds(_rect_from, st.sampled_from([-1.5, 1.5]), st.floats(-1.0, 1.0), small, small)
obstacle_rect = st.one_of(random_rect, covering_k1, inside_k1, on_k1_corner, on_k1_k2_border, outside_k)
obstacle_sets = st.lists(obstacle_rect, min_size=0, max_size=4)


def check_invariants(params, rects, crossing, inflate, seed):
    regions = decompose(params, rects, crossing=crossing, inflate=inflate)
    base = base_rects(params, crossing)
    holes = inflated(params, rects, inflate)
    boxes = [r.bounds for r in regions]
    for r in regions:
        assert r.is_box and r.area > 0
        x0, x1, y0, y1 = r.bounds
        assert x1 - x0 >= params.min_region_size and y1 - y0 >= params.min_region_size
        # inside its parent piece of K, with the parent's priority
        parent = {"K2": "K2", "K3": "K3"}.get(r.kind, "K1")
        assert rect_within(r.bounds, dict(base)[parent]), (r.kind, r.bounds)
        assert r.priority == (1 if parent == "K1" else 0)
        # no piece meets an inflated obstacle
        for h in holes:
            assert overlap_area(r.bounds, h) <= 1e-15, (r.kind, r.bounds, h)
    # pairwise disjoint interiors
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert overlap_area(boxes[i], boxes[j]) <= 1e-15, (boxes[i], boxes[j])
    # random points: in K \ holes  <=>  in exactly one piece
    rng = np.random.default_rng(seed)
    pts = rng.uniform([-0.8, -0.7], [0.8, 0.5], size=(300, 2))
    corners = [(b[i], b[j]) for _, b in base for i in (0, 1) for j in (2, 3)]
    pts = np.vstack([pts, rng.normal(0.0, 0.01, (len(corners), 2)) + np.array(corners)])
    eps = 1e-9
    for p in pts:
        count = sum(inside(b, p, -eps) for b in boxes)  # closed-ish membership
        assert sum(inside(b, p, eps) for b in boxes) <= 1, p  # interiors disjoint
        free = any(inside(b, p, eps) for _, b in base) and not any(inside(h, p, -eps) for h in holes)
        blocked = not any(inside(b, p, -eps) for _, b in base) or any(inside(h, p, eps) for h in holes)
        if free and params.min_region_size < 1e-6:
            assert count >= 1, p
        if blocked:
            assert not any(inside(b, p, eps) for b in boxes), p
    return regions, base, holes


# ---------------------------------------------------------------------------
# Invariants over random obstacle sets
# ---------------------------------------------------------------------------
@examples(60)
@given(obstacle_sets, st.booleans(), st.booleans(), st.integers(0, 2**31 - 1))
def test_partition_invariants_exact(rects, crossing, inflate, seed):
    regions, base, holes = check_invariants(EXACT, rects, crossing, inflate, seed)
    total = sum(r.area for r in regions)
    assert math.isclose(total, reference_area([b for _, b in base], holes), rel_tol=1e-9, abs_tol=1e-12)


@examples(40)
@given(obstacle_sets, st.booleans(), st.integers(0, 2**31 - 1))
def test_min_size_dropping(rects, crossing, seed):
    """With the default min_region_size the result is the exact one minus the thin pieces."""
    check_invariants(PAPER, rects, crossing, True, seed)
    exact = decompose(EXACT, rects, crossing=crossing)
    kept = [r for r in exact if min(r.bounds[1] - r.bounds[0], r.bounds[3] - r.bounds[2]) >= PAPER.min_region_size]
    got = decompose(PAPER, rects, crossing=crossing)
    assert [(r.kind, r.priority, r.bounds) for r in got] == [(r.kind, r.priority, r.bounds) for r in kept]


@examples(30)
@given(obstacle_sets, st.randoms(use_true_random=False))
def test_order_of_obstacles_does_not_matter(rects, rnd):
    shuffled = list(rects)
    rnd.shuffle(shuffled)
    a = decompose(PAPER, rects)
    b = decompose(PAPER, shuffled)
    assert [(r.kind, r.priority, r.bounds) for r in a] == [(r.kind, r.priority, r.bounds) for r in b]


@examples(40)
@given(obstacle_sets)
def test_kinds_and_sorting(rects):
    regions = decompose(EXACT, rects)
    holes = inflated(EXACT, rects, True)
    k1_cutters = sum(dec.rects_overlap(K1, h) for h in holes)
    kinds = {r.kind for r in regions if r.priority == 1}
    if k1_cutters == 0:
        assert kinds == {"K1"}
    elif kinds:
        assert kinds <= {"K1f", "K1b", "K1l", "K1r", "piece"}
    priorities = [r.priority for r in regions]
    assert priorities == sorted(priorities, reverse=True)
    assert all(r.kind in ("K2", "K3") for r in regions if r.priority == 0)


# ---------------------------------------------------------------------------
# The paper's cases
# ---------------------------------------------------------------------------
def test_kbar_is_paper_box():
    r = kbar(PAPER)
    assert (r.kind, r.priority) == ("K1", 1)
    assert np.allclose(r.bounds, (-0.25, 0.25, -0.28, -0.12))
    assert math.isclose(r.area, 0.5 * 0.16)


def test_no_obstacle_gives_k1_k2_k3():
    regions = decompose(PAPER)
    assert [(r.kind, r.priority) for r in regions] == [("K1", 1), ("K2", 0), ("K3", 0)]
    assert np.allclose(regions[1].bounds, (0.25, 0.35, -0.1, 0.1))
    assert np.allclose(regions[2].bounds, (-0.35, -0.25, -0.1, 0.1))
    assert [(r.kind, r.priority) for r in decompose(PAPER, crossing=False)] == [("K1", 1)]


def test_single_obstacle_inside_k1_gives_paper_pieces():
    hole = (-0.05, 0.05, -0.23, -0.17)  # already inflated, strictly inside K1
    regions = decompose(PAPER, [hole], inflate=False)
    assert [(r.kind, r.priority) for r in regions] == [
        ("K1f", 1), ("K1b", 1), ("K1l", 1), ("K1r", 1), ("K2", 0), ("K3", 0)
    ]
    by = {r.kind: r.bounds for r in regions}
    assert np.allclose(by["K1f"], (0.05, 0.25, -0.28, -0.12))
    assert np.allclose(by["K1b"], (-0.25, -0.05, -0.28, -0.12))
    assert np.allclose(by["K1l"], (-0.05, 0.05, -0.17, -0.12))
    assert np.allclose(by["K1r"], (-0.05, 0.05, -0.28, -0.23))


def test_single_raw_obstacle_is_inflated_by_half_foot_plus_margin():
    p = PAPER.replace(foot_length=0.1, foot_width=0.04, obstacle_margin=0.005)
    raw = (-0.01, 0.01, -0.21, -0.19)
    hole = inflate_rect(p, raw)
    assert np.allclose(hole, (-0.065, 0.065, -0.235, -0.165))
    regions = decompose(p, [raw])
    assert [r.kind for r in regions][:4] == ["K1f", "K1b", "K1l", "K1r"]
    assert np.allclose({r.kind: r.bounds for r in regions}["K1f"], (0.065, 0.25, -0.28, -0.12))


def test_paper_obstacle_spans_k1_width():
    """Sect. V-B: a 0.04 x 0.07 obstacle; inflated by the HRP-4 foot it covers K1's width in y."""
    rect = (-0.02, 0.02, -0.235, -0.165)
    regions = decompose(PAPER, [rect])
    assert [(r.kind, r.priority) for r in regions] == [("K1f", 1), ("K1b", 1), ("K2", 0), ("K3", 0)]
    assert np.allclose(regions[0].bounds, (0.165, 0.25, -0.28, -0.12))
    assert np.allclose(regions[1].bounds, (-0.25, -0.165, -0.28, -0.12))
    # shifted forward, the inflated obstacle also clips the corner of K2 (still priority 0, kind K2)
    regions = decompose(PAPER, [(0.08, 0.12, -0.235, -0.165)])
    assert [(r.kind, r.priority) for r in regions] == [("K1b", 1), ("K2", 0), ("K2", 0), ("K3", 0)]
    assert np.allclose(regions[0].bounds, (-0.25, 0.08 - 0.145, -0.28, -0.12))


def test_obstacle_outside_k_gives_plain_decomposition():
    plain = decompose(PAPER)
    for rect in [(1.0, 1.1, -0.2, -0.1), (-0.05, 0.05, 0.5, 0.6), (-0.6, -0.55, -0.2, -0.15)]:
        got = decompose(PAPER, [rect])
        assert [(r.kind, r.bounds) for r in got] == [(r.kind, r.bounds) for r in plain]


def test_obstacle_covering_k1_removes_it():
    regions = decompose(PAPER, [(-0.3, 0.3, -0.35, -0.11)], inflate=False)
    assert [r.kind for r in regions] == ["K2", "K3"]
    assert decompose(PAPER, [(-1, 1, -1, 1)]) == []


def test_obstacle_partly_inside_k1():
    regions = decompose(PAPER, [(0.2, 0.4, -0.2, -0.1)], inflate=False)  # front-left corner of K1
    by = {r.kind: r.bounds for r in regions}
    assert set(by) == {"K1b", "K1r", "K2", "K3"}
    assert np.allclose(by["K1b"], (-0.25, 0.2, -0.28, -0.12))
    assert np.allclose(by["K1r"], (0.2, 0.25, -0.28, -0.2))


def test_obstacle_on_k1_k2_border_cuts_both():
    regions = decompose(PAPER, [(0.22, 0.3, -0.15, 0.0)], inflate=False)
    kinds = [r.kind for r in regions]
    assert "K1b" in kinds and "K1r" in kinds and "K3" in kinds
    k2 = [r.bounds for r in regions if r.kind == "K2"]
    assert k2 and all(r.priority == 0 for r in regions if r.kind == "K2")
    assert math.isclose(sum(overlap_area(b, K2) for b in k2), 0.1 * 0.2 - 0.05 * 0.1)


def test_two_obstacles_in_k1_give_pieces():
    regions = decompose(EXACT, [(-0.2, -0.15, -0.25, -0.2), (0.1, 0.15, -0.2, -0.15)], inflate=False)
    assert {r.kind for r in regions if r.priority == 1} == {"piece"}
    assert math.isclose(sum(r.area for r in regions if r.priority == 1), 0.08 - 2 * 0.05 * 0.05)


def test_subtract_rect_no_overlap_and_touching():
    box = (0.0, 1.0, 0.0, 1.0)
    assert subtract_rect(box, (1.0, 2.0, 0.0, 1.0)) is None  # touching only
    assert subtract_rect(box, (2.0, 3.0, 0.0, 1.0)) is None
    assert subtract_rect(box, (-1.0, 2.0, -1.0, 2.0)) == []


# ---------------------------------------------------------------------------
# Crossing regions K2 / K3
# ---------------------------------------------------------------------------
crossing_params = st.builds(
    lambda fl, fw, cx, cy, ax, ay, ell: PAPER.replace(
        foot_length=fl, foot_width=fw, crossing_x=cx, crossing_y=cy, kar_x=ax, kar_y=ay, lateral_displacement=ell
    ),
    st.floats(0.05, 0.4), st.floats(0.04, 0.25), st.floats(0.02, 0.4), st.floats(0.02, 0.5),
    st.floats(0.1, 0.8), st.floats(0.04, 0.4), st.floats(0.0, 0.4),
)


def sole_overlap(p, params) -> bool:
    """A sole centred at p overlaps (interiors) the support sole centred at the origin."""
    return abs(p[0]) < params.foot_length - 1e-12 and abs(p[1]) < params.foot_width - 1e-12


@examples(60)
@given(crossing_params, st.floats(-0.3, 0.3), st.integers(0, 2**31 - 1))
def test_crossing_regions_clear_support_sole_and_k1(params, center_y, seed):
    k1 = kbar_rect(params)
    k2, k3 = crossing_rects(params, center_y)
    r2, r3 = crossing_regions(params, center_y)
    assert (r2.kind, r2.priority, r3.kind, r3.priority) == ("K2", 0, "K3", 0)
    assert np.allclose(r2.bounds, k2) and np.allclose(r3.bounds, k3)
    assert k2[0] >= 0.0 and k3[1] <= 0.0  # in front of / behind the support foot
    assert math.isclose(k2[1] - k2[0], params.crossing_x) and math.isclose(k2[3] - k2[2], params.crossing_y)
    for k in (k2, k3):
        assert overlap_area(k, k1) <= 1e-15
        rng = np.random.default_rng(seed)
        pts = [(k[i], k[j]) for i in (0, 1) for j in (2, 3)] + list(rng.uniform(k[::2], k[1::2], (50, 2)))
        for p in pts:
            assert not sole_overlap(p, params), (p, k)
    assert overlap_area(k2, k3) <= 1e-15


def test_crossing_regions_closer_when_clear_of_sole_band():
    # K2/K3 y-range entirely right of the sole band and of K1: they may start at x = 0
    k2, k3 = crossing_rects(PAPER, center_y=-0.5)
    assert k2[0] == 0.0 and k3[1] == 0.0
    # y-range misses the sole band but meets K1: starts at K1's front
    k2, _ = crossing_rects(PAPER.replace(foot_length=0.1), center_y=-0.25)
    assert math.isclose(k2[0], 0.25)
    # meets the sole band, K1 shorter than the foot: starts at foot_length
    k2, _ = crossing_rects(PAPER.replace(kar_x=0.3), center_y=0.0)
    assert math.isclose(k2[0], 0.25)


# ---------------------------------------------------------------------------
# Frames, mirroring, world mapping
# ---------------------------------------------------------------------------
def test_mirroring_right_support():
    ob = Obstacle(center=(0.1, 0.2), size=(0.04, 0.07))  # right support at origin: K1 lies at y = +ell
    rects = obstacles_to_canonical_frame([ob], (0.0, 0.0), 0.0, "right")
    assert np.allclose(rects[0], (0.08, 0.12, -0.235, -0.165))
    sup = decompose_for_support(PAPER, [ob], (0.0, 0.0), 0.0, "right", frame="support")
    can = decompose(PAPER, rects)
    assert [(r.kind, r.priority) for r in sup] == [(r.kind, r.priority) for r in can]
    for a, b in zip(sup, can):
        m = b.mirrored()
        assert np.allclose(a.vertices, m.vertices) and np.allclose(a.A, m.A) and np.allclose(a.b, m.b)
    assert all(r.bounds[2] >= 0.12 - 1e-12 for r in sup if r.priority == 1)
    left = decompose_for_support(PAPER, [Obstacle((0.1, -0.2), (0.04, 0.07))], (0.0, 0.0), 0.0, "left")
    assert [r.bounds for r in left] == [r.bounds for r in can]


@examples(40)
@given(
    st.lists(st.builds(Obstacle, st.tuples(st.floats(-2, 2), st.floats(-2, 2)),
                       st.tuples(st.floats(0.01, 0.3), st.floats(0.01, 0.3))), max_size=3),
    st.tuples(st.floats(-2, 2), st.floats(-2, 2)),
    st.floats(-math.pi, math.pi),
    st.sampled_from(["left", "right"]),
)
def test_world_round_trip(obstacles, pos, yaw, foot):
    can = decompose_for_support(PAPER, obstacles, pos, yaw, foot, frame="canonical")
    world = decompose_for_support(PAPER, obstacles, pos, yaw, foot, frame="world")
    sup = decompose_for_support(PAPER, obstacles, pos, yaw, foot, frame="support")
    assert len(can) == len(world) == len(sup)
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    sign = np.array([1.0, -1.0 if foot == "right" else 1.0])
    for rc, rw, rs in zip(can, world, sup):
        # same as the general constructor (the hull of the mapped corners)
        base = rc.mirrored() if foot == "right" else rc
        ref = ConvexRegion(base.vertices @ R.T + np.array(pos), base.kind, base.priority)
        assert _same_polygon(rw, ref, tol=1e-9)
        back = ((rw.vertices - np.array(pos)) @ R) * sign
        assert np.allclose(np.sort(back, axis=0), np.sort(rc.vertices, axis=0), atol=1e-9)
        assert np.allclose(np.sort(rs.vertices, axis=0), np.sort(rc.vertices * sign, axis=0))
        # a point of the world region maps into the canonical region
        assert rc.contains(((rw.centroid - pos) @ R) * sign)
    # the canonical rectangle of each obstacle contains the obstacle's corners
    rects = obstacles_to_canonical_frame(obstacles, pos, yaw, foot)
    for ob, rect in zip(obstacles, rects):
        x0, x1, y0, y1 = ob.bounds
        corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        local = ((corners - np.array(pos)) @ R) * sign
        assert np.all(local[:, 0] >= rect[0] - 1e-9) and np.all(local[:, 0] <= rect[1] + 1e-9)
        assert np.all(local[:, 1] >= rect[2] - 1e-9) and np.all(local[:, 1] <= rect[3] + 1e-9)


def _same_polygon(a: ConvexRegion, b: ConvexRegion, tol: float = 1e-12) -> bool:
    """Same kind, priority and polygon (vertices and half-spaces, up to the starting vertex)."""
    if (a.kind, a.priority, a.vertices.shape, a.A.shape) != (b.kind, b.priority, b.vertices.shape, b.A.shape):
        return False
    k = int(np.argmin(np.linalg.norm(b.vertices - a.vertices[0], axis=1)))
    return (
        bool(np.allclose(a.vertices, np.roll(b.vertices, -k, axis=0), atol=tol))
        and bool(np.allclose(a.A, np.roll(b.A, -k, axis=0), atol=tol))
        and bool(np.allclose(a.b, np.roll(b.b, -k), atol=tol))
    )


@pytest.mark.parametrize("rect", [(-0.25, 0.25, -0.28, -0.12), (0.1, 0.3, 0.0, 0.05), (-1e-3, 0.0, -2.0, 1e-9)])
def test_box_fast_path_is_the_general_constructor(rect):
    """ConvexRegion.box (closed form, lazy) gives the general constructor's polygon: the same vertices and
    b values, the same normals bit for bit (signed zeros included), and decomposition builds its boxes with it."""
    x0, x1, y0, y1 = rect
    fast = ConvexRegion.box(*rect, kind="K2", priority=0)
    ref = ConvexRegion(np.array([[x1, y1], [x0, y0], [x1, y0], [x0, y1]]), kind="K2", priority=0)
    assert np.array_equal(fast.vertices, ref.vertices) and np.array_equal(fast.b, ref.b)
    assert np.array_equal(fast.A, ref.A) and np.array_equal(np.signbit(fast.A), np.signbit(ref.A))
    assert fast.is_box and ref.is_box and fast.bounds == ref.bounds
    assert math.isclose(fast.area, ref.area) and fast.kind_code == ref.kind_code
    assert not fast.vertices.flags.writeable and not fast.b.flags.writeable
    assert decompose(PAPER)[0] == ConvexRegion.box(*dec.kbar_rect(PAPER), kind="K1", priority=1)


def test_box_transformed_fast_path_matches_the_general_constructor():
    """A box's transformed() in closed form = the hull of the rotated corners (vertices from the same start)."""
    rect = (0.1, 0.3, -0.2, 0.05)
    corners = np.array([[rect[0], rect[2]], [rect[1], rect[2]], [rect[1], rect[3]], [rect[0], rect[3]]])
    for yaw in [*np.linspace(-math.pi, math.pi, 17), math.pi / 2, -math.pi / 2, 1e-12]:
        fast = ConvexRegion.box(*rect, kind="K1l", priority=1).transformed(np.array([1.0, -2.0]), yaw)
        R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        ref = ConvexRegion(corners @ R.T + np.array([1.0, -2.0]), kind="K1l", priority=1)
        assert _same_polygon(fast, ref), yaw
        pts = np.random.default_rng(0).uniform(-1, 1, (100, 2)) * 0.3 + ref.centroid
        assert [fast.contains(q) for q in pts] == [ref.contains(q) for q in pts]


def test_canonical_to_support_frame():
    regions = decompose(PAPER)
    assert canonical_to_support_frame(regions, "left") == regions
    mirrored = canonical_to_support_frame(regions, "right")
    assert [r.bounds for r in mirrored] == [r.mirrored().bounds for r in regions]
    assert len(regions_to_world(regions, (1.0, 2.0), 0.0, "left")) == 3


def test_results_are_read_only_and_repeatable():
    a, b = decompose(PAPER), decompose(PAPER)
    assert a is not b and a == b
    with pytest.raises(ValueError):
        a[0].vertices[0, 0] = 1.0
    a.clear()
    assert len(decompose(PAPER)) == 3


# ---------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(center=(math.nan, 0.0), size=(0.1, 0.1)), "Obstacle.center"),
        (dict(center=(0.0,), size=(0.1, 0.1)), "Obstacle.center"),
        (dict(center="ab", size=(0.1, 0.1)), "Obstacle.center"),
        (dict(center=(0.0, 0.0), size=(0.0, 0.1)), "Obstacle.size"),
        (dict(center=(0.0, 0.0), size=(0.1, -1.0)), "Obstacle.size"),
        (dict(center=(0.0, 0.0), size=(0.1, math.inf)), "Obstacle.size"),
    ],
)
def test_obstacle_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Obstacle(**kwargs)


def test_obstacle_normalises_to_float_tuples():
    ob = Obstacle(center=np.array([1, 2]), size=[0.1, 0.2])
    assert ob.center == (1.0, 2.0) and ob.size == (0.1, 0.2) and hash(ob) == hash(Obstacle((1, 2), (0.1, 0.2)))
    assert np.allclose(ob.bounds, (0.95, 1.05, 1.9, 2.1))


@pytest.mark.parametrize(
    "rect, msg",
    [
        ((0.1, 0.0, 0.0, 1.0), r"obstacles\[0\]: need x_min < x_max"),
        ((0.0, 1.0, 0.0, 0.0), r"obstacles\[0\]: need x_min < x_max"),
        ((0.0, math.nan, 0.0, 1.0), r"obstacles\[0\]: bounds must be finite"),
        ((0.0, 1.0, 0.0), r"obstacles\[0\]: must be \(x_min"),
        ("abcd", r"obstacles\[0\]: must be \(x_min"),
    ],
)
def test_rect_validation(rect, msg):
    with pytest.raises(ValueError, match=msg):
        decompose(PAPER, [rect])


def test_frame_and_foot_validation():
    with pytest.raises(ValueError, match="support_foot"):
        decompose_for_support(PAPER, [], (0, 0), 0.0, "middle")
    with pytest.raises(ValueError, match="frame"):
        decompose_for_support(PAPER, [], (0, 0), 0.0, "left", frame="body")
    with pytest.raises(ValueError, match="support_pos"):
        decompose_for_support(PAPER, [], (0, 0, 0), 0.0, "left")
    with pytest.raises(ValueError, match="support_yaw"):
        obstacles_to_canonical_frame([], (0, 0), math.nan, "left")
    with pytest.raises(ValueError, match=r"obstacles\[0\]: must be an Obstacle"):
        decompose_for_support(PAPER, [(0, 1, 0, 1)], (0, 0), 0.0, "left")


# ---------------------------------------------------------------------------
# Timing (deselected by default: pytest -m benchmark)
# ---------------------------------------------------------------------------
@pytest.mark.benchmark
def test_timing():
    one = [(-0.02, 0.02, -0.235, -0.165)]
    four = one + [(0.2, 0.25, -0.1, 0.0), (-0.3, -0.2, -0.3, -0.25), (0.1, 0.12, -0.3, -0.29)]
    for obs, budget_us in (([], 60.0), (one, 100.0), (four, 300.0)):  # cold budgets
        n = 2000
        t = timeit.timeit(lambda: decompose(PAPER, obs), number=n) / n * 1e6
        print(f"{len(obs)} obstacles: {t:.1f} us")
        assert t < budget_us
