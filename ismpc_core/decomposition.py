"""Decomposition of the kinematic admissible region K into convex sub-regions (paper Sect. IV).

Everything here is expressed as *displacements* ``Delta = f^1 - f^0`` of the
first predicted footstep from the support foot, in metres, in the
**canonical frame**: the support-foot frame (x forward, y left) of a *left*
support foot, i.e. the swing foot is the right one and K-bar is centred at
``(0, -ell)``. For a right support foot the actual support-frame regions are the
canonical ones mirrored (y -> -y, :meth:`ConvexRegion.mirrored`); the helpers
:func:`obstacles_to_canonical_frame`, :func:`canonical_to_support_frame`,
:func:`regions_to_world` and :func:`decompose_for_support` do the book-keeping.

Sub-regions (paper notation, all axis-aligned boxes in the canonical frame):

* ``K1`` = K-bar (Sect. III-D): centre ``(0, -ell)``, size ``d_{a,x} x d_{a,y}``
  = ``kar_x x kar_y``, priority ``p = 1``. K1 is "extended as much as possible
  along x" (Sect. IV-D) simply by choosing ``kar_x``; it is not changed here.
* ``K2`` (front) / ``K3`` (back) of the support foot (Sect. IV-D), size
  ``crossing_x x crossing_y``, priority ``p = 0`` (see :func:`crossing_regions`).
* With obstacles (Sect. IV-E), every rectangle of K = K1 u K2 u K3 is cut
  around the inflated obstacles into non-overlapping boxes that inherit the
  priority (and, for K2/K3, the kind) of the rectangle they come from. A K1 cut
  by exactly one obstacle gives the paper's ``K1f``, ``K1b`` (front/back of the
  obstacle, full K1 width in y), ``K1l``, ``K1r`` (left/right of it, the rest).
  A K1 cut by two or more obstacles gives pieces of kind ``"piece"``.

Obstacles are axis-aligned rectangles ``(x_min, x_max, y_min, y_max)`` [m] in
the canonical frame. Unless ``inflate=False`` they are grown by half the foot
(``foot_length/2`` in x, ``foot_width/2`` in y) plus ``obstacle_margin`` on every
side, so that a sole (``foot_length x foot_width``, centred at the footstep and
aligned with the support foot) whose centre is outside the inflated rectangle
keeps at least ``obstacle_margin`` from the obstacle.

Performance: the geometry is done on Python floats and the boxes are built in
closed form by :meth:`ConvexRegion.box` (its arrays are read-only, so a region
can be shared). Nothing is memoised here: these are pure functions, and the MPC
keeps the regions of its current support foot for the whole step
(``ISMPC._first_step_regions``), so it decomposes once per footstep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Literal, Sequence

from .params import ISMPCParams
from .regions import ConvexRegion

#: An axis-aligned rectangle ``(x_min, x_max, y_min, y_max)`` [m].
Rect = tuple[float, float, float, float]
FootName = Literal["left", "right"]
Frame = Literal["canonical", "support", "world"]

#: Two rectangles whose overlap is thinner than this [m] are considered only touching.
_TOUCH_TOL = 1e-12
#: Order of the single-obstacle piece tags (front, back, left, right w.r.t. the obstacle).
_TAG_ORDER = {"": 0, "f": 1, "b": 2, "l": 3, "r": 4}


# ---------------------------------------------------------------------------
# Obstacles
# ---------------------------------------------------------------------------
def _pair(name: str, value: object) -> tuple[float, float]:
    try:
        x, y = value  # type: ignore[misc]
        x, y = float(x), float(y)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: must be a length-2 sequence of numbers [m], got {value!r}") from exc
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return x, y


@dataclass(frozen=True)
class Obstacle:
    """An axis-aligned rectangular obstacle on the ground, in the world frame.

    ``center``: (x, y) [m]; ``size``: (s_x, s_y) [m], both > 0 (paper Sect. V-B:
    0.04 x 0.07). The feet must not land on it. Hashable (tuples of floats).
    """

    center: tuple[float, float]
    size: tuple[float, float]

    def __post_init__(self) -> None:
        center = _pair("Obstacle.center", self.center)
        size = _pair("Obstacle.size", self.size)
        if not (size[0] > 0.0 and size[1] > 0.0):
            raise ValueError(f"Obstacle.size: both entries must be > 0 [m], got {self.size!r}")
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "size", size)

    @property
    def bounds(self) -> Rect:
        """World-frame ``(x_min, x_max, y_min, y_max)`` [m]."""
        (cx, cy), (sx, sy) = self.center, self.size
        return (cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2)


def _check_foot(foot: str) -> None:
    if foot not in ("left", "right"):
        raise ValueError(f"support_foot: must be 'left' or 'right', got {foot!r}")


def obstacles_to_canonical_frame(
    obstacles: Iterable[Obstacle],
    support_pos: Sequence[float],
    support_yaw: float,
    support_foot: FootName,
) -> list[Rect]:
    """World obstacles -> rectangles in the canonical (left-support) frame, for :func:`decompose`.

    ``support_pos``: (2,) world position of the support foot f^0 [m];
    ``support_yaw``: its yaw [rad]; ``support_foot``: "left" or "right".
    A point maps as ``p_s = R(yaw)^T (p_w - f^0)``, then ``y -> -y`` for a right
    support foot. A world rectangle rotated by the support yaw is replaced by its
    axis-aligned bounding box in the support frame (conservative: it contains
    the obstacle).
    """
    _check_foot(support_foot)
    px, py = _pair("support_pos", support_pos)
    yaw = float(support_yaw)
    if not math.isfinite(yaw):
        raise ValueError(f"support_yaw: must be finite [rad], got {support_yaw!r}")
    c, s = math.cos(yaw), math.sin(yaw)
    ac, as_ = abs(c), abs(s)
    sign = -1.0 if support_foot == "right" else 1.0
    out: list[Rect] = []
    for i, ob in enumerate(obstacles):
        if not isinstance(ob, Obstacle):
            raise ValueError(f"obstacles[{i}]: must be an Obstacle, got {type(ob).__name__}")
        dx, dy = ob.center[0] - px, ob.center[1] - py
        cx, cy = c * dx + s * dy, sign * (-s * dx + c * dy)
        hx, hy = ob.size[0] / 2, ob.size[1] / 2
        ex, ey = ac * hx + as_ * hy, as_ * hx + ac * hy
        out.append((cx - ex, cx + ex, cy - ey, cy + ey))
    return out


def _box(rect: Rect, kind: str, priority: int) -> ConvexRegion:
    return ConvexRegion.box(*rect, kind=kind, priority=priority)


def _bounds_of(region: ConvexRegion) -> Rect:
    """(x_min, x_max, y_min, y_max) of an axis-aligned box region [m]."""
    if not region.is_box:
        raise ValueError(f"region {region.kind}: expected an axis-aligned box in the canonical frame")
    return region.bounds


# ---------------------------------------------------------------------------
# Base regions K1 (= K-bar), K2, K3
# ---------------------------------------------------------------------------
def kbar_rect(params: ISMPCParams) -> Rect:
    """K-bar of Sect. III-D for a left support foot: ``|x| <= d_ax/2``, ``|y + ell| <= d_ay/2`` [m]."""
    hx, hy, ell = params.kar_x / 2, params.kar_y / 2, params.lateral_displacement
    return (-hx, hx, -ell - hy, -ell + hy)


def kbar(params: ISMPCParams) -> ConvexRegion:
    """K-bar = K1: box centred at ``(0, -ell)``, ``kar_x x kar_y`` [m], kind "K1", priority 1."""
    return _box(kbar_rect(params), "K1", 1)


def crossing_rects(params: ISMPCParams, center_y: float = 0.0) -> tuple[Rect, Rect]:
    """Rectangles of K2 (front) and K3 (back) of the support foot, Sect. IV-D [m].

    Geometry (canonical frame, support sole centred at the origin, both soles
    ``L x W`` = ``foot_length x foot_width``, same orientation): a swing sole
    centred at ``(x, y)`` overlaps the support sole iff ``|x| < L`` and ``|y| < W``.
    K2/K3 span ``y in [center_y - crossing_y/2, center_y + crossing_y/2]``
    (default: centred on the support foot, so the swing foot can be put right in
    front of / behind it) and ``x in [x_0, x_0 + crossing_x]`` (K2) and its mirror
    ``x in [-x_0 - crossing_x, -x_0]`` (K3), with the smallest ``x_0 >= 0`` such that

    * ``x_0 >= L`` if the y-range meets the band ``|y| < W`` (no sole overlap
      for any foot centre in the region), and
    * ``x_0 >= d_ax/2`` if the y-range meets K1's y-range (no overlap with K1).

    With the paper's values (L = 0.25, d_ax = 0.5, 0.1 x 0.2 regions) this gives
    K2 = [0.25, 0.35] x [-0.1, 0.1], K3 = [-0.35, -0.25] x [-0.1, 0.1].
    """
    cy = float(center_y)
    if not math.isfinite(cy):
        raise ValueError(f"crossing center_y: must be finite [m], got {center_y!r}")
    y0, y1 = cy - params.crossing_y / 2, cy + params.crossing_y / 2
    _, k1x1, k1y0, k1y1 = kbar_rect(params)
    x0 = 0.0
    if y0 < params.foot_width and y1 > -params.foot_width:
        x0 = max(x0, params.foot_length)
    if y0 < k1y1 and y1 > k1y0:
        x0 = max(x0, k1x1)
    x1 = x0 + params.crossing_x
    return (x0, x1, y0, y1), (-x1, -x0, y0, y1)


def crossing_regions(params: ISMPCParams, center_y: float = 0.0) -> tuple[ConvexRegion, ConvexRegion]:
    """K2 (front) and K3 (back) as ConvexRegions, priority 0; see :func:`crossing_rects`."""
    k2, k3 = crossing_rects(params, center_y)
    return _box(k2, "K2", 0), _box(k3, "K3", 0)


def _base_rects(params: ISMPCParams, crossing: bool, center_y: float) -> tuple[tuple[str, int, Rect], ...]:
    base = [("K1", 1, kbar_rect(params))]
    if crossing:
        k2, k3 = crossing_rects(params, center_y)
        base += [("K2", 0, k2), ("K3", 0, k3)]
    return tuple(base)


def base_regions(params: ISMPCParams, crossing: bool = True, center_y: float = 0.0) -> list[ConvexRegion]:
    """The obstacle-free decomposition of K: [K1] or [K1, K2, K3] (Sect. IV-D)."""
    return decompose(params, (), crossing=crossing, crossing_center_y=center_y)


# ---------------------------------------------------------------------------
# Rectangle arithmetic
# ---------------------------------------------------------------------------
def inflate_rect(params: ISMPCParams, rect: Rect) -> Rect:
    """Grow an obstacle by ``foot_length/2 + obstacle_margin`` in x and ``foot_width/2 + obstacle_margin`` in y."""
    mx = params.foot_length / 2 + params.obstacle_margin
    my = params.foot_width / 2 + params.obstacle_margin
    x0, x1, y0, y1 = rect
    return (x0 - mx, x1 + mx, y0 - my, y1 + my)


def rects_overlap(a: Rect, b: Rect, tol: float = _TOUCH_TOL) -> bool:
    """True if the interiors of two rectangles intersect (by more than ``tol`` [m] on both axes)."""
    return a[0] < b[1] - tol and b[0] < a[1] - tol and a[2] < b[3] - tol and b[2] < a[3] - tol


def subtract_rect(box: Rect, hole: Rect) -> list[tuple[str, Rect]] | None:
    """``box`` minus the interior of ``hole`` as disjoint boxes tagged f/b/l/r, or None if they don't overlap.

    Paper Sect. IV-E: ``f`` (front, x > hole) and ``b`` (back, x < hole) take the
    full y-extent of ``box``; ``l`` (left, y > hole) and ``r`` (right, y < hole)
    take the rest, i.e. the x-extent of the hole clipped to ``box``. Empty
    pieces are omitted (a hole covering ``box`` gives ``[]``).
    """
    bx0, bx1, by0, by1 = box
    hx0, hx1, hy0, hy1 = hole
    if not rects_overlap(box, hole):
        return None
    out: list[tuple[str, Rect]] = []
    if hx1 < bx1 - _TOUCH_TOL:
        out.append(("f", (hx1, bx1, by0, by1)))
    if hx0 > bx0 + _TOUCH_TOL:
        out.append(("b", (bx0, hx0, by0, by1)))
    cx0, cx1 = max(bx0, hx0), min(bx1, hx1)
    if hy1 < by1 - _TOUCH_TOL:
        out.append(("l", (cx0, cx1, hy1, by1)))
    if hy0 > by0 + _TOUCH_TOL:
        out.append(("r", (cx0, cx1, by0, hy0)))
    return out


def _cut(base: Rect, holes: Sequence[Rect]) -> tuple[list[tuple[str, Rect]], int]:
    """Recursive guillotine cut of ``base`` minus ``holes``; returns (tagged pieces, number of cutting holes)."""
    pieces: list[tuple[str, Rect]] = [("", base)]
    n_cut = 0
    for hole in holes:
        new: list[tuple[str, Rect]] = []
        cut = False
        for tag, p in pieces:
            res = subtract_rect(p, hole)
            if res is None:
                new.append((tag, p))
            else:
                cut = True
                new.extend((tag or t, q) for t, q in res)
        pieces = new
        n_cut += cut
    return pieces, n_cut


def _validate_rects(obstacles: Iterable[Sequence[float]]) -> list[Rect]:
    out: list[Rect] = []
    for i, ob in enumerate(obstacles):
        try:
            vals = tuple(float(v) for v in ob)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"obstacles[{i}]: must be (x_min, x_max, y_min, y_max) [m], got {ob!r}") from exc
        if len(vals) != 4:
            raise ValueError(f"obstacles[{i}]: must be (x_min, x_max, y_min, y_max) [m], got {ob!r}")
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f"obstacles[{i}]: bounds must be finite, got {ob!r}")
        x0, x1, y0, y1 = vals
        if not (x1 > x0 and y1 > y0):
            raise ValueError(f"obstacles[{i}]: need x_min < x_max and y_min < y_max, got {ob!r}")
        out.append((x0, x1, y0, y1))
    return out


# ---------------------------------------------------------------------------
# Entry points
# ---------------------------------------------------------------------------
def _decompose_rects(
    params: ISMPCParams, holes: tuple[Rect, ...], crossing: bool, center_y: float
) -> tuple[ConvexRegion, ...]:
    min_size = params.min_region_size
    keyed: list[tuple[tuple, ConvexRegion]] = []
    for idx, (kind, priority, rect) in enumerate(_base_rects(params, crossing, center_y)):
        pieces, n_cut = _cut(rect, holes)
        for tag, (x0, x1, y0, y1) in pieces:
            if x1 - x0 < min_size or y1 - y0 < min_size:
                continue
            if kind == "K1" and n_cut == 1:
                name = "K1" + tag
            elif kind == "K1" and n_cut > 1:
                name = "piece"
            else:
                name = kind
            order = _TAG_ORDER[tag] if n_cut == 1 else 0
            keyed.append(((-priority, idx, order, x0, y0, x1, y1), _box((x0, x1, y0, y1), name, priority)))
    keyed.sort(key=lambda kr: kr[0])
    return tuple(r for _, r in keyed)


def decompose(
    params: ISMPCParams,
    obstacles: Iterable[Sequence[float]] = (),
    crossing: bool = True,
    inflate: bool = True,
    *,
    crossing_center_y: float = 0.0,
) -> list[ConvexRegion]:
    """Decompose K (minus the obstacles) into non-overlapping convex sub-regions K_nu (Sect. IV-A, D, E).

    Args:
        params: ISMPCParams (K-bar ``kar_x, kar_y, lateral_displacement``; K2/K3
            ``crossing_x, crossing_y``; feet ``foot_length, foot_width``;
            ``obstacle_margin``; ``min_region_size``).
        obstacles: rectangles ``(x_min, x_max, y_min, y_max)`` [m] in the
            canonical (left-support) frame, e.g. from
            :func:`obstacles_to_canonical_frame`. Any number; overlapping is fine.
        crossing: include the crossing regions K2/K3 (False: standard K-bar only).
        inflate: grow each obstacle by half the foot plus ``obstacle_margin``
            (False: the rectangles are already the forbidden foot-centre sets).
        crossing_center_y: y-centre of K2/K3 [m] (see :func:`crossing_rects`).

    Returns:
        Boxes (ConvexRegion, canonical frame) with pairwise disjoint interiors
        whose union is K minus the interiors of the (inflated) obstacles, up to
        dropped pieces thinner than ``min_region_size`` along x or y. Sorted by
        priority (high first), then parent region (K1, K2, K3), then f/b/l/r, then
        position. Kinds: "K1", "K2", "K3"; "K1f", "K1b", "K1l", "K1r" when K1
        is cut by exactly one obstacle; "piece" for K1 cut by several. May be
        empty if the obstacles cover all of K. The regions are read-only.

    Raises:
        ValueError: an obstacle is not 4 finite numbers with x_min < x_max, y_min < y_max.
    """
    holes = _validate_rects(obstacles)
    if inflate:
        holes = [inflate_rect(params, h) for h in holes]
    return list(_decompose_rects(params, tuple(sorted(holes)), bool(crossing), float(crossing_center_y)))


def canonical_to_support_frame(regions: Iterable[ConvexRegion], support_foot: FootName) -> list[ConvexRegion]:
    """Canonical regions -> actual support-foot frame: unchanged for left support, y -> -y for right."""
    _check_foot(support_foot)
    regions = list(regions)
    if support_foot == "left":
        return regions
    out = []
    for r in regions:
        x0, x1, y0, y1 = _bounds_of(r)
        out.append(_box((x0, x1, -y1, -y0), r.kind, r.priority))
    return out


def regions_to_world(
    regions: Iterable[ConvexRegion],
    support_pos: Sequence[float],
    support_yaw: float,
    support_foot: FootName,
) -> list[ConvexRegion]:
    """Canonical regions of displacements -> world-frame regions of the footstep f^1 [m].

    ``f^1 = f^0 + R(yaw) M Delta`` with ``M = diag(1, -1)`` for a right support
    foot (identity for left); the inverse of :func:`obstacles_to_canonical_frame`.
    """
    _check_foot(support_foot)
    origin = _pair("support_pos", support_pos)
    yaw = float(support_yaw)
    if not math.isfinite(yaw):
        raise ValueError(f"support_yaw: must be finite [rad], got {support_yaw!r}")
    out = []
    for r in regions:
        x0, x1, y0, y1 = _bounds_of(r)
        if support_foot == "right":
            y0, y1 = -y1, -y0
        out.append(_box((x0, x1, y0, y1), r.kind, r.priority).transformed(origin, yaw))
    return out


def _decompose_for_support(
    params: ISMPCParams,
    obstacles: tuple[Obstacle, ...],
    support_pos: tuple[float, float],
    support_yaw: float,
    support_foot: FootName,
    crossing: bool,
    inflate: bool,
    frame: Frame,
    crossing_center_y: float,
) -> tuple[ConvexRegion, ...]:
    rects = obstacles_to_canonical_frame(obstacles, support_pos, support_yaw, support_foot)
    regions = decompose(params, rects, crossing, inflate, crossing_center_y=crossing_center_y)
    if frame == "canonical":
        return tuple(regions)
    if frame == "support":
        return tuple(canonical_to_support_frame(regions, support_foot))
    return tuple(regions_to_world(regions, support_pos, support_yaw, support_foot))


def decompose_for_support(
    params: ISMPCParams,
    obstacles: Iterable[Obstacle],
    support_pos: Sequence[float],
    support_yaw: float,
    support_foot: FootName,
    crossing: bool = True,
    inflate: bool = True,
    frame: Frame = "support",
    *,
    crossing_center_y: float = 0.0,
) -> list[ConvexRegion]:
    """World obstacles + support foot -> decomposition of K in the requested frame.

    ``frame``: "support" (displacement ``Delta`` in the actual support-foot
    frame, i.e. ``R(yaw)^T (f^1 - f^0)``; mirrored for a right support foot --
    what the kinematic constraint (5) needs), "canonical" (left-support
    convention, as returned by :func:`decompose`) or "world" (positions of
    ``f^1``, for plotting/logging). Other arguments as in :func:`decompose` and
    :func:`obstacles_to_canonical_frame`.
    """
    if frame not in ("canonical", "support", "world"):
        raise ValueError(f"frame: must be 'canonical', 'support' or 'world', got {frame!r}")
    _check_foot(support_foot)
    obs = tuple(obstacles)
    for i, ob in enumerate(obs):
        if not isinstance(ob, Obstacle):
            raise ValueError(f"obstacles[{i}]: must be an Obstacle, got {type(ob).__name__}")
    pos = _pair("support_pos", support_pos)
    yaw = float(support_yaw)
    if not math.isfinite(yaw):
        raise ValueError(f"support_yaw: must be finite [rad], got {support_yaw!r}")
    return list(
        _decompose_for_support(
            params, obs, pos, yaw, support_foot, bool(crossing), bool(inflate), frame, float(crossing_center_y)
        )
    )


__all__ = [
    "Obstacle",
    "Rect",
    "base_regions",
    "canonical_to_support_frame",
    "crossing_rects",
    "crossing_regions",
    "decompose",
    "decompose_for_support",
    "inflate_rect",
    "kbar",
    "kbar_rect",
    "obstacles_to_canonical_frame",
    "rects_overlap",
    "regions_to_world",
    "subtract_rect",
]
