"""Swing-foot trajectory to the first predicted footstep (paper Sect. III-E).

Phases of the single support ``s in [0, 1]``: the foot first rises (quintic
smoothstep to the step height ``h`` over ``s in [0, LIFT]``), keeps ``h``,
and comes down over ``[1 - LIFT, 1]`` (zero velocity and acceleration at
lift-off and touch-down). It moves horizontally only during
``[H_START, H_END]``, when it is already clear of the ground (about 0.4 h at
``H_START``), so that it does not scuff a small obstacle it was placed next
to; the horizontal motion is a quintic from the current reference (position,
velocity, acceleration) to the target at rest, re-planned every sample over the
remaining window, so that a footstep moved by the MPC mid-swing is
re-targeted smoothly (position, velocity and acceleration stay continuous: no
acceleration step of the swing leg, whose 8 kg would otherwise jolt the
robot's angular momentum). A target that
still moves after ``H_END`` is reached by touch-down.

Crossing steps (target laterally inside the stance sole's band) are routed
*around* the stance sole: the foot first moves along x, staying outside the
stance band laterally, until it is clear of the stance sole in x; only then
does it move laterally to the target. With ``crossing_swing = "direct"`` they
go straight to the target like any other step: the swing sole then sweeps
over the stance sole's footprint, which a real robot's legs would not allow
but a simulator without self-collision (DART's default) does; it halves the
path and its accelerations, and is what a swing planner unaware of crossing
steps does. ``"tangent"`` takes the shortest route that keeps the soles apart:
while the straight line to the target would sweep the swing sole over the
stance sole, the foot aims at the next corner of :func:`crossing_route` (of the
stance sole inflated by the swing sole and ``CROSSING_CLEARANCE``: the nearer
toe or heel corner on its own side, or, starting on the far side after a
crossing step, back around the heel or toe through one or two corners); once the
line clears the sole, at the target. Both axes move from the start, so the route
is about as short as the direct one; it is what a shortened crossing step uses
(:mod:`ismpc_core.timing`), and what the DART plant is driven with. Distances are in the stance foot's
frame (yaw 0), ``side`` = +1 if the swing foot is the left one. The crossing geometry is in
:mod:`ismpc_core.swing_route` (re-exported here).

With ``swing_max_accel`` > 0 (issue #17: the swing leg's acceleration shifts the stance CoP,
which the LIP does not see) the horizontal motion is time-scaled instead, each axis bang-coast-bang
under the limit (:mod:`ismpc_core.swing_profile`, :func:`bounded_step`): a crossing step passes
the inflated corner at speed (:func:`ismpc_core.swing_gate.gated_profiles`); a straight swing whose quintic fits under
the limit keeps the quintic. The MPC's reach box (:func:`accel_reach_box`) and the timing's
shortest step (:func:`route_time`) follow the same limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .swing_gate import gated_profiles
from .swing_profile import bang_bang, fastest_to_rest, min_accel, min_time, reach_end, reach_interval, time_to
from .swing_route import (CORNER_TIME_FLOOR, CROSSING_CLEARANCE, crossing_corner, crossing_route,  # noqa: F401
                          held_axis, keep_soles_apart, needs_crossing, sweeps_stance_sole, tangent_aim)

#: fraction of the remaining horizontal window given to the x motion of a crossing step
CROSSING_X_FRACTION = 0.6
#: the swing foot's horizontal speed is capped at this multiple of ``swing_max_speed`` (the norm;
#: the bounded time scaling caps each axis at it over sqrt(2))
SPEED_CAP_FACTOR = 2.5
LIFT = 0.35  # rise / descent fraction of the single support
H_START, H_END = 0.15, 0.85  # horizontal motion window (fractions of the single support)


def quintic_to_rest(p: float, v: float, a: float, p_T: float, T: float, dt: float) -> tuple[float, float, float]:
    """Position, velocity, acceleration after ``dt`` of the quintic (p, v, a) -> (p_T, 0, 0) in ``T`` [s]."""
    if T <= dt + 1e-12:
        return p_T, 0.0, 0.0
    d = p_T - p
    c3 = (20.0 * d - 12.0 * v * T - 3.0 * a * T**2) / (2.0 * T**3)
    c4 = (-30.0 * d + 16.0 * v * T + 3.0 * a * T**2) / (2.0 * T**4)
    c5 = (12.0 * d - 6.0 * v * T - a * T**2) / (2.0 * T**5)
    t = dt
    return (
        p + v * t + 0.5 * a * t**2 + c3 * t**3 + c4 * t**4 + c5 * t**5,
        v + a * t + 3.0 * c3 * t**2 + 4.0 * c4 * t**3 + 5.0 * c5 * t**4,
        a + 6.0 * c3 * t + 12.0 * c4 * t**2 + 20.0 * c5 * t**3,
    )


def quintic_peak(p: float, v: float, a: float, p_T: float, T: float) -> float:
    """Largest |acceleration| [m/s^2] of the quintic (p, v, a) -> (p_T, 0, 0) in ``T`` [s] (at an
    end or where its jerk vanishes); ``inf`` for ``T`` within rounding of 0 and a state off the target."""
    if T <= 1e-9:
        return 0.0 if p == p_T and v == 0.0 else math.inf
    d = p_T - p
    c3 = (20.0 * d - 12.0 * v * T - 3.0 * a * T**2) / (2.0 * T**3)
    c4 = (-30.0 * d + 16.0 * v * T + 3.0 * a * T**2) / (2.0 * T**4)
    c5 = (12.0 * d - 6.0 * v * T - a * T**2) / (2.0 * T**5)
    ts = [0.0, T]
    qa, qb, qc = 60.0 * c5, 24.0 * c4, 6.0 * c3  # the jerk's coefficients
    if abs(qa) > 1e-300:
        disc = qb * qb - 4.0 * qa * qc
        if disc >= 0.0:
            r = math.sqrt(disc)
            ts += [(-qb - r) / (2.0 * qa), (-qb + r) / (2.0 * qa)]
    elif abs(qb) > 1e-300:
        ts.append(-qc / qb)
    return max(abs(a + 6.0 * c3 * t + 12.0 * c4 * t * t + 20.0 * c5 * t**3) for t in ts if 0.0 <= t <= T)


def _smoothstep(u: float) -> tuple[float, float]:
    """Quintic 0 -> 1 on u in [0, 1] and its derivative (zero slope and curvature at the ends)."""
    u = min(max(u, 0.0), 1.0)
    return u**3 * (10 - 15 * u + 6 * u**2), 30 * u**2 * (1 - u) ** 2


def bump(s: float, height: float, T_ss: float) -> tuple[float, float]:
    """Height [m] and vertical velocity [m/s] at swing phase ``s``: rise, hold, descend."""
    s = min(max(s, 0.0), 1.0)
    if s <= LIFT:
        z, dz = _smoothstep(s / LIFT)
        return height * z, height * dz / (LIFT * T_ss)
    if s >= 1.0 - LIFT:
        z, dz = _smoothstep((1.0 - s) / LIFT)
        return height * z, -height * dz / (LIFT * T_ss)
    return height, 0.0


@dataclass
class SwingPlan:
    """Per-swing memory: the phase at which a crossing's lateral motion may start, the
    horizontal acceleration of the reference [m/s^2] (zero while the speed cap holds it back)
    and whether the bounded time scaling has taken over."""

    y_start_phase: float | None = None  # None: not a crossing step
    acc: np.ndarray = field(default_factory=lambda: np.zeros(2))
    #: with an acceleration limit: the swing has left the quintic for the bounded time scaling
    #: (it stays there until touch-down: no switching back and forth)
    bounded: bool = False


def swing_step(
    pos: np.ndarray,
    vel: np.ndarray,
    target: np.ndarray,
    stance: np.ndarray,
    side: float,
    t_ss: float,
    T_ss: float,
    dt: float,
    height: float,
    foot_length: float,
    foot_width: float,
    plan: SwingPlan,
    speed_cap: float = np.inf,
    route: str = "around",
    max_accel: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Next (position (3,), velocity (3,)) of the swing foot; ``t_ss`` = time since lift-off [s].

    ``route``: how a crossing step passes the stance sole, ``"around"`` (x first, then y),
    ``"tangent"`` (the shortest route around it) or ``"direct"`` (straight over its footprint);
    see the module docstring.
    The horizontal speed (norm of the velocity, and distance per sample over ``dt``) is
    saturated at ``speed_cap`` [m/s].

    ``max_accel`` [m/s^2] > 0: the horizontal motion is time-scaled with each axis's acceleration
    under ``max_accel`` and its speed under ``speed_cap / sqrt(2)`` (:func:`bounded_step`);
    0: the quintic to rest (the paper's generator, bit for bit)."""
    s = t_ss / T_ss
    new_p, new_v = np.empty(3), np.empty(3)
    new_p[2], new_v[2] = bump(s + dt / T_ss, height, T_ss)
    if s + dt / T_ss <= H_START + 1e-12:  # still rising in place
        new_p[:2], new_v[:2] = pos[:2], 0.0
        return new_p, new_v
    s_end = H_END if s < H_END - 1e-12 else 1.0  # a target still moving late is reached by touch-down
    if (route == "tangent" and s_end == H_END and (H_END - s) * T_ss <= dt + 1e-12
            and ((not plan.acc.any() and float(np.hypot(*vel[:2])) > 0.0)  # the cap held it back
                 or float(np.hypot(*(target[:2] - pos[:2]))) > speed_cap * dt)):
        # held back by the speed cap, the foot is not at rest on the target when the window closes:
        # it goes on to touch-down rather than stopping dead (a velocity step of the speed cap in
        # one sample, 200-300 m/s^2, on the step after a crossing step)
        s_end = 1.0
    if route not in ("around", "tangent", "direct"):
        raise ValueError(f"route: must be 'around', 'tangent' or 'direct', got {route!r}")
    corners = None  # crossing_route(pos, target, ...), once per sample where it is needed
    if max_accel > 0.0:
        T_h = (s_end - s) * T_ss
        corners = () if route == "direct" else crossing_route(pos, target, stance, side, foot_length, foot_width)
        straight = not corners
        # a straight swing whose quintic respects the limit keeps it (smooth: the plain walk's
        # nominal swings, whose acceleration steps would otherwise jolt the stance CoP), but not
        # over its last sample, where quintic_to_rest snaps to the target
        if plan.bounded or T_h <= dt + 1e-12 or not (straight and max(quintic_peak(float(pos[a]), float(vel[a]), float(plan.acc[a]), float(target[a]), T_h)
                                 for a in (0, 1)) <= max_accel):
            plan.bounded = True
            new_p[:2], new_v[:2] = bounded_step(pos, vel, target, stance, side, T_h, dt, foot_length, foot_width,
                                                 plan, speed_cap / math.sqrt(2.0), route, max_accel, (1.0 - s) * T_ss,
                                                 corners)
            return new_p, new_v
    if plan.y_start_phase is None and route == "around" and needs_crossing(pos, target, stance, side, foot_length, foot_width):
        s0 = max(s, H_START)
        plan.y_start_phase = s0 + CROSSING_X_FRACTION * (s_end - s0)
    acc = plan.acc
    if route == "tangent":
        T_h = (s_end - s) * T_ss
        goals, T_aim = tangent_aim(pos, target, stance, side, foot_length, foot_width, T_h, corners)
        times = (T_aim, T_aim)
    elif plan.y_start_phase is not None and s < plan.y_start_phase:
        T_x = (plan.y_start_phase - s) * T_ss
        # stay laterally clear of the stance sole until x is past it
        y_hold = stance[1] + side * max((pos[1] - stance[1]) * side, foot_width)
        goals, times = (target[0], y_hold), (T_x, T_x)
    else:
        T_h = (s_end - s) * T_ss
        goals, times = (target[0], target[1]), (T_h, T_h)
    px, py = float(pos[0]), float(pos[1])  # (Python floats: the same IEEE arithmetic as numpy scalars, faster)
    (x, vx, ax), (y, vy, ay) = (quintic_to_rest(q, float(vel[a]), float(acc[a]), float(goals[a]), float(times[a]), dt)
                                for a, q in ((0, px), (1, py)))
    new_p[0], new_v[0], acc[0], new_p[1], new_v[1], acc[1] = x, vx, ax, y, vy, ay
    # horizontal speed cap, on the norm (the direction of motion is kept); the step and the speed
    # from the floats (np.hypot of the same float64 values)
    d, v = float(np.hypot(x - px, y - py)), float(np.hypot(vx, vy))
    if d > speed_cap * dt or v > speed_cap:
        if d > speed_cap * dt:
            step = new_p[:2] - pos[:2]
            new_p[:2] = pos[:2] + step * (speed_cap * dt / d)
        if v > speed_cap:
            new_v[:2] *= speed_cap / v
        acc[:] = 0.0
    if route == "tangent":
        keep_soles_apart(new_p, new_v, acc, target, stance, foot_length, foot_width)
    return new_p, new_v


def bounded_step(
    pos: np.ndarray, vel: np.ndarray, target: np.ndarray, stance: np.ndarray, side: float, T: float, dt: float,
    foot_length: float, foot_width: float, plan: SwingPlan, cap: float, route: str, accel: float,
    T_touch_down: float | None = None, corners: tuple[tuple[float, float], ...] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Next horizontal (position (2,), velocity (2,)) of a swing whose axes are time-scaled with
    the acceleration under ``accel`` [m/s^2] and the speed under ``cap`` [m/s], each
    (:mod:`ismpc_core.swing_profile`), to the target at rest in the ``T`` [s] left (where that
    cannot be done under the limit, by ``T_touch_down`` [s], the time left to touch-down, which the
    reach box counts on; beyond, as fast as the limit allows).

    A crossing step ("tangent" or "around") passes the corner of :func:`crossing_route` without
    stopping (:func:`gated_profiles`: the held axis reaches the corner's line when the lead axis
    passes it, at speed). Routes through two corners (the step after a crossing step, legs
    crossed) go to rest at the first corner in :func:`tangent_aim`'s time, then on: slower, but
    under the same limits. ``corners``: ``crossing_route(pos, target, ...)`` if the caller has it
    (``()`` for ``"direct"``; None: computed here)."""
    if corners is None:
        corners = () if route == "direct" else crossing_route(pos, target, stance, side, foot_length, foot_width)
    profiles = None
    if len(corners) == 1:
        profiles = gated_profiles(pos, vel, target, stance, corners[0], foot_length, foot_width, T, accel, cap)
        if profiles is None and T_touch_down is not None and T_touch_down > T:
            profiles = gated_profiles(pos, vel, target, stance, corners[0], foot_length, foot_width, T_touch_down,
                                      accel, cap, strict=False)
    if profiles is None:
        goal, T_goal = (target[0], target[1]), T
        if corners:
            goal, T_goal = tangent_aim(pos, target, stance, side, foot_length, foot_width, T, corners)
        d = [float(goal[a]) - float(pos[a]) for a in (0, 1)]
        # where an axis cannot make it in time, both take its shortest time: from rest the path
        # stays the straight line (which crossing_route checked), not a curve into the stance sole
        T_goal = max(T_goal, *(min_time(d[a], float(vel[a]), 0.0, accel, cap)
                               if min_accel(d[a], float(vel[a]), 0.0, T_goal, cap) > accel else 0.0 for a in (0, 1)))
        profiles = [bang_bang(d[a], float(vel[a]), 0.0, T_goal, accel, cap) for a in (0, 1)]
    new_p, new_v = np.empty(2), np.empty(2)
    for a in (0, 1):
        dp, v = profiles[a].state(dt)
        new_p[a], new_v[a] = float(pos[a]) + dp, v
        plan.acc[a] = (v - float(vel[a])) / dt  # the sample's mean acceleration
    if route == "tangent":
        keep_soles_apart(new_p, new_v, plan.acc, target, stance, foot_length, foot_width)
    return new_p, new_v


def route_time(
    pos: np.ndarray, target: np.ndarray, stance: np.ndarray, side: float, foot_length: float, foot_width: float,
    route: str, max_speed: float, vel=(0.0, 0.0), max_accel: float = 0.0, cap: float = math.inf,
) -> float:
    """Horizontal time [s] the swing foot needs from ``pos`` to ``target`` at a mean speed of
    ``max_speed`` per axis (the model of :func:`reach_box`), along its ``route``: one straight leg,
    or for a crossing step routed around the stance sole the legs through the corners of
    :func:`crossing_route`, which :func:`tangent_aim` follows (the soles must clear each other first: the legs follow each
    other).

    With ``max_accel`` > 0 [m/s^2], at least the time of the bounded swing (:func:`bounded_step`,
    from the velocity ``vel`` [m/s], speed under ``cap`` per axis): each axis's time-optimal
    profile to the target; past one corner, the held axis (:func:`held_axis`) crosses the band
    only from the instant the lead axis can have passed the corner's line, from rest there (a
    bound the gated swing can meet); through more corners, to rest at each."""
    corners = ()
    if route != "direct":
        corners = crossing_route(pos, target, stance, side, foot_length, foot_width)
    pts = [pos, *corners, target]
    legs = list(zip(pts, pts[1:]))
    t_speed = sum(max(abs(float(b[0] - a[0])), abs(float(b[1] - a[1]))) for a, b in legs) / max_speed
    if max_accel <= 0.0:
        return t_speed
    v = (float(vel[0]), float(vel[1]))
    if not corners:
        return max(t_speed, *(min_time(float(target[a] - pos[a]), v[a], 0.0, max_accel, cap) for a in (0, 1)))
    h = held_axis(pos, target, stance, corners[0], foot_length, foot_width) if len(corners) == 1 else None
    if h is None:  # to rest at each corner
        t = 0.0
        for i, (a, b) in enumerate(legs):
            u = v if i == 0 else (0.0, 0.0)
            t += max(min_time(float(b[k]) - float(a[k]), u[k], 0.0, max_accel, cap) for k in (0, 1))
        return max(t_speed, t)
    lead = 1 - h
    t_c = _line_time(float(corners[0][lead]) - float(pos[lead]), v[lead], max_accel, cap)
    t_held = t_c + min_time(float(target[h]) - float(corners[0][h]), 0.0, 0.0, max_accel, cap)
    t_lead = min_time(float(target[lead] - pos[lead]), v[lead], 0.0, max_accel, cap)
    return max(t_speed, t_held, t_lead)


def _line_time(x: float, v: float, accel: float, cap: float) -> float:
    """Shortest time [s] to move ``x`` [m] from velocity ``v`` [m/s] at ``accel`` [m/s^2] with
    the speed under ``cap``, arriving at any speed (the lead axis at the corner's line)."""
    if x == 0.0:
        return 0.0
    s = 1.0 if x > 0.0 else -1.0
    x, v = abs(x), min(max(s * v, -cap), cap)
    t_cap = (cap - v) / accel  # reaches the cap after t_cap, having covered x_cap
    x_cap = v * t_cap + 0.5 * accel * t_cap * t_cap
    if x <= x_cap:
        return (-v + math.sqrt(v * v + 2.0 * accel * x)) / accel
    return t_cap + (x - x_cap) / cap


def reach_box(
    pos: np.ndarray, stance: np.ndarray, t_ss: float, T_ss: float, max_speed: float, min_size: float
) -> tuple[float, float, float, float]:
    """Displacements ``f^1 - f^0`` the swing foot can still reach (support frame, yaw 0) [m].

    The swing foot at ``pos`` can move horizontally until touch-down; at an
    average ``max_speed`` per axis it covers at most
    ``max_speed * (T_ss - max(t_ss, H_START T_ss))``. This is the time-varying
    part of the kinematic admissible region; the box never shrinks below
    ``min_size``.
    """
    r = max(max_speed * (T_ss - max(t_ss, H_START * T_ss)), 0.0)
    r = max(r, 0.5 * min_size + 1e-9)
    dx, dy = float(pos[0] - stance[0]), float(pos[1] - stance[1])
    return dx - r, dx + r, dy - r, dy + r


def crossing_reach_box(
    pos: np.ndarray, stance: np.ndarray, corner: tuple[float, float], t_ss: float, T_ss: float, max_speed: float,
    min_size: float, via: tuple[tuple[float, float], ...] = (),
) -> tuple[float, float, float, float]:
    """:func:`reach_box` for a crossing step on the tangent route: the foot first reaches the
    sole's ``corner`` (the last of :func:`crossing_route`, after the corners ``via``), then covers
    what time is left, per axis, from there (support frame, yaw 0) [m]."""
    r = max(max_speed * (T_ss - max(t_ss, H_START * T_ss)), 0.0)
    r -= route_offset(pos, (*via, corner))
    r = max(r, 0.5 * min_size + 1e-9)
    dx, dy = corner[0] - float(stance[0]), corner[1] - float(stance[1])
    return dx - r, dx + r, dy - r, dy + r


def accel_reach_box(
    pos: np.ndarray, vel: np.ndarray, stance: np.ndarray, t_ss: float, T_ss: float, max_accel: float, cap: float,
    min_size: float, corner: tuple[float, float] | None = None, foot_length: float = 0.0, foot_width: float = 0.0,
    region: tuple[float, float, float, float] | None = None, memo: dict | None = None,
) -> tuple[float, float, float, float]:
    """Displacements ``f^1 - f^0`` (support frame, yaw 0) [m] the bounded swing (acceleration
    under ``max_accel`` [m/s^2], speed under ``cap`` [m/s], per axis) can reach and stop at by
    touch-down, from its position ``pos`` AND velocity ``vel``
    (:func:`ismpc_core.swing_profile.reach_interval`: centred ``v T / 2`` ahead, half-width
    ``A T^2 / 4 - v^2 / (4 A)`` below the cap), ``T`` the horizontal time left. Past a ``corner``
    of the inflated stance sole (a crossing step), the held axis (:func:`held_axis`) is reached
    from the corner's coordinate, at rest there, in the time left once the lead axis can have
    passed the corner's line (of the inner boxes :func:`_crossing_accel_box` offers, the one that
    covers most of ``region``, a sub-region's bounds in the same frame). Each side at least
    ``min_size``. ``memo``: a dict shared by the calls of one sample (the same swing state, clock and
    limits; only ``corner`` and ``region`` differ), which keeps the box before the corner, the same
    for every sub-region."""
    T = max(T_ss - max(t_ss, H_START * T_ss), 0.0)
    v = (float(vel[0]), float(vel[1]))
    base = None if memo is None else memo.get("accel_base")
    if base is None:
        rel = (float(pos[0] - stance[0]), float(pos[1] - stance[1]))
        base = [rel[a] + r for a in (0, 1) for r in reach_interval(v[a], T, max_accel, cap)]
        if memo is not None:
            memo["accel_base"] = base
    box = list(base)
    if corner is not None:
        # the held axis: the band is inside the corner's coordinate on that axis
        target_inside = (float(stance[0]), float(stance[1]))
        h = held_axis(pos, target_inside, stance, corner, foot_length, foot_width)
        if h is not None:
            box = _crossing_accel_box(box, h, pos, v, stance, corner, T, max_accel, cap, region)
    for a in (0, 1):
        if box[2 * a + 1] - box[2 * a] < min_size:
            m = 0.5 * (box[2 * a] + box[2 * a + 1])
            box[2 * a], box[2 * a + 1] = m - 0.5 * min_size - 1e-9, m + 0.5 * min_size + 1e-9
    return box[0], box[1], box[2], box[3]


def _crossing_accel_box(box: list[float], h: int, pos: np.ndarray, v: tuple[float, float], stance: np.ndarray,
                        corner: tuple[float, float], T: float, accel: float, cap: float,
                        region: tuple[float, float, float, float] | None = None) -> list[float]:
    """:func:`accel_reach_box` past a corner, a box of targets every one of which the gated swing
    reaches (an inner bound of the non-rectangular set): the lead axis at least ``delta`` beyond
    the corner's line, for which its fastest profile to the nearest such target passes the line at
    ``t_c``; the held axis to its corner coordinate at rest (``t_h``), then from rest there, from
    ``max(t_c, t_h)`` on (:func:`_held_reach`). Of a few ``delta`` (0 to 8 cm) the one whose box covers most of
    ``region`` (without one: the largest box)."""
    lead = 1 - h
    # (Python floats once: the loop below runs for every crossing region of every sample)
    s_lead, s_h, p_lead, p_h = float(stance[lead]), float(stance[h]), float(pos[lead]), float(pos[h])
    v_lead, v_h = v[lead], v[h]
    out = 1.0 if corner[lead] > s_lead else -1.0
    line = corner[lead] - p_lead  # displacement of the lead axis to the corner's line
    c_lead, c_h = corner[lead] - s_lead, corner[h] - s_h
    far = box[2 * lead + 1] if out > 0.0 else box[2 * lead]  # the lead axis's reach
    d1 = c_h + s_h - p_h
    t_h = min_time(d1, v_h, 0.0, accel, cap)
    # the held extent of the region bounds the held side of every box's covered part
    # (max/min of two floats as the builtins' comparisons, see swing_profile: this loop runs for
    # every crossing region of every sample)
    held_cover = math.inf
    if region is not None:
        held_cover = region[2 * h + 1] - region[2 * h]
        held_cover = 0.0 if 0.0 > held_cover else held_cover
    best = None
    for delta in (0.0, 0.01, 0.02, 0.04, 0.08):
        near = c_lead + out * delta
        if (far - near) * out < 0.0:
            break
        lead_iv = (near, far) if out > 0.0 else (far, near)
        if region is not None:  # the part of the region the box covers
            r0, r1 = region[2 * lead], region[2 * lead + 1]
            lead_iv = (r0 if r0 > lead_iv[0] else lead_iv[0], r1 if r1 < lead_iv[1] else lead_iv[1])
        lead_len = lead_iv[1] - lead_iv[0]
        lead_len = 0.0 if 0.0 > lead_len else lead_len
        if best is not None and lead_len * held_cover <= best[0]:
            break  # neither this delta nor a larger one (a shorter lead side) covers more
        t_c = time_to(*fastest_to_rest(near + s_lead - p_lead, v_lead, accel, cap), line)
        if t_c is None:
            continue
        lo, hi = _held_reach(d1, v_h, t_c, t_h, T, accel, cap)
        held_iv = (c_h + lo, c_h + hi)
        if region is not None:
            r0, r1 = region[2 * h], region[2 * h + 1]
            held_iv = (r0 if r0 > held_iv[0] else held_iv[0], r1 if r1 < held_iv[1] else held_iv[1])
        held_len = held_iv[1] - held_iv[0]
        area = lead_len * (0.0 if 0.0 > held_len else held_len)
        if best is None or area > best[0]:
            best = (area, near, lo, hi)
    out_box = list(box)
    if best is None:  # nothing beyond the line is reachable: the corner itself
        out_box[2 * lead], out_box[2 * lead + 1] = c_lead, c_lead
        out_box[2 * h], out_box[2 * h + 1] = c_h, c_h
        return out_box
    _, near, lo, hi = best
    if out > 0.0:
        out_box[2 * lead] = max(out_box[2 * lead], near)
    else:
        out_box[2 * lead + 1] = min(out_box[2 * lead + 1], near)
    out_box[2 * h], out_box[2 * h + 1] = c_h + lo, c_h + hi
    return out_box


def _held_reach(d1: float, v: float, t_c: float, t_h: float, T: float, accel: float, cap: float,
                ) -> tuple[float, float]:
    """Displacements [m] from its corner coordinate (``d1`` [m] away, velocity ``v`` [m/s]) that
    the held axis reaches at rest by ``T`` [s], crossing the corner's line at ``t_c`` at the
    fastest speed ``vc`` it can have there (monotone towards it: bisection on :func:`min_accel`),
    or, if it cannot be there by ``t_c``, from rest at ``t_h``: the interval from the ``vc = 0``
    one's near end to the ``vc`` one's far end (the ends move continuously with ``vc``)."""
    if t_h >= t_c or t_c <= 0.0:
        t_s = max(t_c, t_h)
        return reach_interval(0.0, T - t_s, accel, cap) if t_s < T else (0.0, 0.0)
    s = 1.0 if d1 >= 0.0 else -1.0
    T2 = T - t_c
    if T2 <= 0.0:
        return 0.0, 0.0
    lo_vc, hi_vc = 0.0, max(min(cap, 2.0 * s * d1 / t_c - s * v, accel * T2), 0.0)
    if min_accel(d1, v, s * hi_vc, t_c, cap) > accel:
        for _ in range(30):
            mid = 0.5 * (lo_vc + hi_vc)
            if min_accel(d1, v, s * mid, t_c, cap) <= accel:
                lo_vc = mid
            else:
                hi_vc = mid
        hi_vc = lo_vc
    up = s > 0.0  # the interval from the near end of vc = 0's to the far end of vc's
    near, far = reach_end(0.0, T2, accel, cap, not up), reach_end(s * hi_vc, T2, accel, cap, up)
    return (near, far) if up else (far, near)


def intersect_boxes(a: tuple[float, float, float, float], b: tuple[float, float, float, float],
                    min_size: float) -> tuple[float, float, float, float]:
    """The intersection of two (x0, x1, y0, y1) boxes [m]; where it is thinner than ``min_size``
    along an axis, ``b``'s extent there (the second box is the binding model)."""
    out = []
    for k in (0, 2):
        lo, hi = max(a[k], b[k]), min(a[k + 1], b[k + 1])
        out += [lo, hi] if hi - lo >= min_size else [b[k], b[k + 1]]
    return out[0], out[1], out[2], out[3]


def route_offset(pos, corners: tuple[tuple[float, float], ...]) -> float:
    """Per-axis (Chebyshev) length [m] of the route from ``pos`` through ``corners``: what
    :func:`reach_box`'s model spends before the last corner."""
    pts = [(float(pos[0]), float(pos[1])), *corners]
    return sum(max(abs(b[0] - a[0]), abs(b[1] - a[1])) for a, b in zip(pts, pts[1:]))
