"""Crossing-step geometry of the swing foot (paper Sect. III-E, issue #17): whether a straight swing
would sweep the swing sole over the stance sole, the corners of the stance sole inflated by the
swing sole and ``CROSSING_CLEARANCE`` that the tangent route passes (:func:`crossing_route`),
where it aims (:func:`tangent_aim`), which axis a bounded swing holds outside until the other
has passed a corner (:func:`held_axis`), and the last-resort correction that keeps the soles
apart (:func:`keep_soles_apart`). Distances in the stance foot's frame (yaw 0) [m]; ``side`` = +1
if the swing foot is the left one. The trajectories that use it: :mod:`ismpc_core.swing`.
"""

from __future__ import annotations

import math

import numpy as np

#: gap kept between the two soles by the tangent crossing route [m]
CROSSING_CLEARANCE = 0.02
#: the tangent route gives the leg to the corner at least this share of the time left: a quintic
#: re-planned over a vanishing horizon near the corner overshoots it (measured: up to 1000 m/s^2
#: and paths 0.28 m longer than the detour without the floor; with it, never longer than the
#: detour and at most 2/3 of its peak acceleration)
CORNER_TIME_FLOOR = 0.5


def needs_crossing(
    start: np.ndarray, target: np.ndarray, stance: np.ndarray, side: float, foot_length: float, foot_width: float
) -> bool:
    """True if going straight would sweep the swing sole over the stance sole."""
    lateral_target = (target[1] - stance[1]) * side
    lateral_start = (start[1] - stance[1]) * side
    inside_band = lateral_target < foot_width
    passes_x = abs(target[0] - stance[0]) >= foot_length or np.sign(target[0] - stance[0]) != np.sign(
        start[0] - stance[0]
    )
    return bool(inside_band and lateral_start >= lateral_target and passes_x)


def sweeps_stance_sole(
    pos: np.ndarray, target: np.ndarray, stance: np.ndarray, foot_length: float, foot_width: float
) -> bool:
    """True if the swing sole, moved straight from ``pos`` to ``target``, would overlap the stance
    sole on the way: the segment of the sole centres crosses the open box ``|dx| < foot_length,
    |dy| < foot_width`` around the stance centre (two equal soles, yaw 0; Liang-Barsky clip)."""
    return _sweeps(float(pos[0]), float(pos[1]), float(target[0]), float(target[1]), float(stance[0]),
                   float(stance[1]), foot_length, foot_width)


def _sweeps(px: float, py: float, qx: float, qy: float, sx: float, sy: float, foot_length: float,
            foot_width: float) -> bool:
    """:func:`sweeps_stance_sole` from (px, py) to (qx, qy), the stance sole at (sx, sy), on Python
    floats (the same IEEE arithmetic as numpy's float64; the tangent route tests a dozen legs per
    sub-region every sample). The two axes' clip is unrolled and ``min``/``max`` of two floats are
    written as the comparisons the builtins make (``min(a, b)`` is ``b if b < a else a``): the
    same results without a loop and four builtin calls per axis."""
    p0, p1 = px - sx, py - sy
    d0, d1 = qx - px, qy - py
    hx, hy = foot_length - 1e-9, foot_width - 1e-9
    tx, ty = p0 + d0, p1 + d1
    if abs(tx) < hx and abs(ty) < hy:  # the target overlaps a little (a footstep at K2/K3's edge):
        hx, hy = abs(tx), abs(ty)  # that much overlap, on either axis, is the footstep's, not the route's
    t0, t1 = 0.0, 1.0
    if d0 == 0.0:
        if abs(p0) >= hx:
            return False
    else:
        ta, tb = (-hx - p0) / d0, (hx - p0) / d0
        lo, hi = (tb if tb < ta else ta), (tb if tb > ta else ta)
        t0, t1 = (lo if lo > t0 else t0), (hi if hi < t1 else t1)
        if t0 >= t1:
            return False
    if d1 == 0.0:
        return not abs(p1) >= hy  # (as the first axis's test: a NaN does not reject, as before)
    ta, tb = (-hy - p1) / d1, (hy - p1) / d1
    lo, hi = (tb if tb < ta else ta), (tb if tb > ta else ta)
    t0, t1 = (lo if lo > t0 else t0), (hi if hi < t1 else t1)
    return not t0 >= t1


def crossing_corner(
    target: np.ndarray, stance: np.ndarray, side: float, foot_length: float, foot_width: float
) -> tuple[float, float]:
    """The corner of the stance sole, inflated by the swing sole and ``CROSSING_CLEARANCE``, that
    a crossing step passes: toe for a target in front, heel behind, on the swing foot's side [m]."""
    fwd = 1.0 if target[0] >= stance[0] else -1.0
    return (float(stance[0] + fwd * (foot_length + CROSSING_CLEARANCE)),
            float(stance[1] + side * (foot_width + CROSSING_CLEARANCE)))


def _inflated_corners(stance: np.ndarray, foot_length: float, foot_width: float) -> list[tuple[float, float]]:
    """The four corners of the stance sole inflated by the swing sole and ``CROSSING_CLEARANCE`` [m]."""
    ex, ey = foot_length + CROSSING_CLEARANCE, foot_width + CROSSING_CLEARANCE
    return [(float(stance[0] + sx * ex), float(stance[1] + sy * ey)) for sx in (1.0, -1.0) for sy in (1.0, -1.0)]


def crossing_route(
    pos: np.ndarray, target: np.ndarray, stance: np.ndarray, side: float, foot_length: float, foot_width: float,
) -> tuple[tuple[float, float], ...]:
    """The corners of the inflated stance sole that the tangent route passes on its way from
    ``pos`` to ``target``, in order [m]: none while the straight line clears the stance sole, or
    the target is at most ``CROSSING_CLEARANCE`` away;
    else :func:`crossing_corner` if neither leg through it sweeps the sole (a crossing step from
    the swing foot's own side); else the shortest route through one, then two adjacent, corners
    whose legs all clear the sole. The last case is the step after a crossing step: the swing
    foot starts on the far side of the stance sole (legs crossed) and must go back around its
    heel or toe; aiming at the crossing corner there would cut across the stance sole."""
    # Python floats once (the MPC's reach box asks for every sub-region, the swing every sample);
    # the arithmetic below is crossing_corner's and sweeps_stance_sole's, in the same order
    px, py, tx, ty = float(pos[0]), float(pos[1]), float(target[0]), float(target[1])
    s0, s1 = float(stance[0]), float(stance[1])
    if not _sweeps(px, py, tx, ty, s0, s1, foot_length, foot_width):
        return ()
    if math.hypot(tx - px, ty - py) <= CROSSING_CLEARANCE:
        # a few mm to a target at the sole's edge: straight on, keep_soles_apart keeps it out of the
        # sole; a detour to a corner would be longer than the way
        return ()
    corner = (s0 + (1.0 if tx >= s0 else -1.0) * (foot_length + CROSSING_CLEARANCE),  # crossing_corner
              s1 + side * (foot_width + CROSSING_CLEARANCE))
    if (not _sweeps(px, py, corner[0], corner[1], s0, s1, foot_length, foot_width)
            and not _sweeps(corner[0], corner[1], tx, ty, s0, s1, foot_length, foot_width)):
        return (corner,)

    def clear(a, b) -> bool:
        return not _sweeps(a[0], a[1], b[0], b[1], s0, s1, foot_length, foot_width)

    p, t = (px, py), (tx, ty)
    corners = _inflated_corners(stance, foot_length, foot_width)
    routes = [(c,) for c in corners if clear(p, c) and clear(c, t)]
    if not routes:
        # adjacent corners share one coordinate: the leg between them runs along the inflated sole's edge
        routes = [(a, b) for a in corners for b in corners
                  if a != b and (a[0] == b[0] or a[1] == b[1]) and clear(p, a) and clear(b, t)]
    if not routes:
        # the foot is already over the stance sole (its target moved out under it by a fraction of
        # a mm, or it lifted off overlapping): route from where it leaves across an edge (the
        # nearest that clears the way to the target; keep_soles_apart moves it out), rather than
        # detour to a corner and back
        exits = []
        for a, c in _sole_exits(p, t, stance, foot_length, foot_width):
            q = [p[0], p[1]]
            q[a] = c
            exits.append((q[0], q[1]))
        for q in exits:  # straight on where that clears the sole
            if clear(q, t):
                return ()
        for q in exits:
            routes = [(c,) for c in corners if clear(q, c) and clear(c, t)]
            if routes:
                p = q
                break
        else:
            return (corner,)

    def length(r) -> float:
        pts = [p, *r, t]
        return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:]))

    return min(routes, key=length)


def tangent_aim(
    pos: np.ndarray, target: np.ndarray, stance: np.ndarray, side: float, foot_length: float, foot_width: float,
    T: float, route: tuple[tuple[float, float], ...] | None = None,
) -> tuple[tuple[float, float], float]:
    """Where the tangent route aims now, and in how much time [s] of the ``T`` left: the target in
    ``T``; or, while the straight line would sweep the stance sole, the first corner of
    :func:`crossing_route` in the share of ``T`` that its distance has in the route's length (each
    leg then runs at the same mean speed), at least ``CORNER_TIME_FLOOR`` of the share of the
    legs up to the second corner (of ``T`` through a single corner). ``route``: the
    :func:`crossing_route` of these arguments if the caller has it (None: computed here)."""
    if route is None:
        route = crossing_route(pos, target, stance, side, foot_length, foot_width)
    if not route:
        return (float(target[0]), float(target[1])), T
    pts = [(float(pos[0]), float(pos[1])), *route, (float(target[0]), float(target[1]))]
    legs = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:])]
    # the floor is a share of the time for the legs up to the next corner (all of T through one
    # corner): a short first leg of a two-corner route does not take half of the time left
    total = max(sum(legs), 1e-12)
    return route[0], max(T * legs[0] / total, CORNER_TIME_FLOOR * T * (legs[0] + legs[1]) / total)


def held_axis(
    pos: np.ndarray, target, stance: np.ndarray, corner: tuple[float, float], foot_length: float, foot_width: float,
) -> int | None:
    """The axis (0 x, 1 y) that a swing past ``corner`` holds on its outer side until the other
    has passed the corner's line (:func:`ismpc_core.swing_gate.gated_profiles`): one along which
    the foot is outside the inflated stance sole and the target inside its band (y first); None if
    there is none, or the foot is already past the other axis's line."""
    e = (foot_length + CROSSING_CLEARANCE, foot_width + CROSSING_CLEARANCE)
    rel = [float(pos[a] - stance[a]) for a in (0, 1)]
    for h in (1, 0):
        if abs(rel[h]) >= e[h] - 1e-9 and abs(float(target[h] - stance[h])) < e[h]:
            lead = 1 - h
            if abs(rel[lead]) >= e[lead] - 1e-9 and (rel[lead] > 0.0) == (corner[lead] > stance[lead]):
                return None  # already past the lead line: the straight line clears the sole
            return h
    return None


def _sole_exits(
    p, target: np.ndarray, stance: np.ndarray, foot_length: float, foot_width: float,
) -> list[tuple[int, float]]:
    """Where the swing sole at ``p`` overlaps the stance sole more than its ``target`` does (the
    target's own overlap, a footstep at K2/K3's edge, is allowed on its side, as in
    :func:`sweeps_stance_sole`): the edges it can leave across (the toe or heel line, and the
    side), as (axis, coordinate [m]), the nearest first; none where it does not overlap."""
    dx, dy = float(p[0] - stance[0]), float(p[1] - stance[1])
    tx, ty = float(target[0] - stance[0]), float(target[1] - stance[1])
    overlaps = abs(tx) < foot_length and abs(ty) < foot_width
    sx, sy = (1.0 if dx >= 0.0 else -1.0), (1.0 if dy >= 0.0 else -1.0)
    x_edge = abs(tx) if overlaps and (tx >= 0.0) == (sx > 0.0) else foot_length
    y_edge = abs(ty) if overlaps and (ty >= 0.0) == (sy > 0.0) else foot_width
    if not (abs(dx) < x_edge - 1e-12 and abs(dy) < y_edge - 1e-12):
        return []
    exits = [(x_edge - abs(dx), 0, float(stance[0] + sx * x_edge)), (y_edge - abs(dy), 1, float(stance[1] + sy * y_edge))]
    return [(a, c) for _, a, c in sorted(exits)]


def keep_soles_apart(
    p: np.ndarray, v: np.ndarray, acc: np.ndarray, target: np.ndarray, stance: np.ndarray, foot_length: float,
    foot_width: float,
) -> None:
    """Where the re-planned quintic would cut the corner (a fast swing leaves the corner with
    speed), move the foot back out of the stance sole's footprint across its nearest edge
    (:func:`_sole_exits`), and stop its motion into it: the tangent route's soles never overlap
    more than the target's, and the correction is the overlap, a few mm, not a jump across the
    sole."""
    exits = _sole_exits(p, target, stance, foot_length, foot_width)
    if not exits:
        return
    a, bound = exits[0]
    outward = -1.0 if bound < stance[a] else 1.0
    p[a] = bound
    if v[a] * outward < 0.0:
        v[a] = 0.0
        acc[a] = 0.0
