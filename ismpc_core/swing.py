"""Swing-foot trajectory to the first predicted footstep (paper Sect. III-E).

Horizontal motion: a cubic from the current reference (position, velocity) to
the target with zero velocity, re-planned every sample over the remaining
time, so that a footstep moved by the MPC mid-swing is re-targeted smoothly
(position and velocity stay continuous). Vertical motion: the bump
``z(s) = 64 h s^3 (1 - s)^3`` over the single-support phase ``s in [0, 1]``
(peak ``h`` at mid-swing, zero velocity at lift-off and touch-down).

Crossing steps (target laterally inside the stance sole's band) are routed
*around* the stance sole: the foot first moves along x, staying outside the
stance band laterally, until it is clear of the stance sole in x; only then
does it move laterally to the target. Distances are in the stance foot's
frame (yaw 0), ``side`` = +1 if the swing foot is the left one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: fraction of the remaining swing given to the x motion of a crossing step
CROSSING_X_FRACTION = 0.6


def cubic_to_rest(p: float, v: float, p_T: float, T: float, dt: float) -> tuple[float, float]:
    """Position and velocity after ``dt`` of the cubic (p, v) -> (p_T, 0) in time ``T`` [s]."""
    if T <= dt + 1e-12:
        return p_T, 0.0
    a = (3.0 * (p_T - p) - 2.0 * v * T) / T**2
    b = (-2.0 * (p_T - p) + v * T) / T**3
    return p + v * dt + a * dt**2 + b * dt**3, v + 2.0 * a * dt + 3.0 * b * dt**2


def bump(s: float, height: float, T_ss: float) -> tuple[float, float]:
    """Height [m] and vertical velocity [m/s] at swing phase ``s``."""
    s = min(max(s, 0.0), 1.0)
    z = 64.0 * height * s**3 * (1.0 - s) ** 3
    dz = 64.0 * height * (3 * s**2 * (1 - s) ** 3 - 3 * s**3 * (1 - s) ** 2) / T_ss
    return z, dz


@dataclass
class SwingPlan:
    """Per-swing memory: the phase at which a crossing's lateral motion may start."""

    y_start_phase: float | None = None  # None: not a crossing step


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
) -> tuple[np.ndarray, np.ndarray]:
    """Next (position (3,), velocity (3,)) of the swing foot; ``t_ss`` = time since lift-off [s]."""
    s = t_ss / T_ss
    T_rem = T_ss - t_ss
    if plan.y_start_phase is None and needs_crossing(pos, target, stance, side, foot_length, foot_width):
        plan.y_start_phase = s + CROSSING_X_FRACTION * (1.0 - s)
    new_p, new_v = np.empty(3), np.empty(3)
    if plan.y_start_phase is not None and s < plan.y_start_phase:
        T_x = (plan.y_start_phase - s) * T_ss
        new_p[0], new_v[0] = cubic_to_rest(pos[0], vel[0], target[0], T_x, dt)
        # stay laterally clear of the stance sole until x is past it
        y_hold = stance[1] + side * max((pos[1] - stance[1]) * side, foot_width)
        new_p[1], new_v[1] = cubic_to_rest(pos[1], vel[1], y_hold, T_x, dt)
    else:
        new_p[0], new_v[0] = cubic_to_rest(pos[0], vel[0], target[0], T_rem, dt)
        new_p[1], new_v[1] = cubic_to_rest(pos[1], vel[1], target[1], T_rem, dt)
    new_p[2], new_v[2] = bump(s + dt / T_ss, height, T_ss)
    return new_p, new_v
