"""The bounded swing past one corner of the inflated stance sole without stopping there (issue #17).

A crossing step's swing foot holds one axis (the *held* one, :func:`ismpc_core.swing_route.held_axis`)
on its outer side until the other (the *lead* axis) has passed the corner's line; then the held
axis crosses the band. The lead axis runs its own bang-coast-bang profile to the target, at rest
after ``T_lead`` [s] and passing the line at ``t_c`` [s]; the held axis reaches the corner's
coordinate at ``t_c`` at a velocity ``v_c`` [m/s] and the target at rest at ``T``. Both are chosen
for a small larger peak acceleration [m/s^2] of the two axes (:class:`Gate`).

``v_c``, for each ``t_c``, exactly: the minimum of ``max(f, g)`` with ``f`` non-increasing and ``g``
non-decreasing over an interval (:func:`minimax_crossing`), at an end or where they cross, found by
a safeguarded regula falsi (Illinois) in a few evaluations. Why the terms are monotone, with
``F(d, v0, v1, T)`` = :func:`ismpc_core.swing_profile.min_accel`, the smallest peak covering ``d``
in ``T`` from ``v0`` to ``v1`` (what a double integrator reaches under a bounded input and speed is
a convex set of its start and end states, so ``F`` is quasi-convex in each argument): the held axis
goes ``D1`` to the corner's coordinate from velocity ``u``, then ``D2`` beyond it (both in the
crossing's direction); ``F(D1, u, v_c, t_c)`` is smallest at the constant acceleration's arrival
speed ``2 D1 / t_c - u``, the top of the interval of ``v_c``, so it is non-increasing on it; ``F(D2,
v_c, 0, T - t_c)`` is smallest at the constant deceleration's ``v_c = 2 D2 / (T - t_c)`` (or the
speed cap below it), non-decreasing above it. Where it dominates there, that is the minimum; else
the two cross above it.

``T_lead``: a golden-section search over ``[shortest, T]`` as before (16 iterations), now over
that exact, cheap inner minimum (it was a nested golden-section search of 20: 2.0 ms per call on
the DART runs' crossing samples, 0.2 ms now). The outer cost is not unimodal everywhere (a held axis
that must first stop its motion into the band, or a lead held back by the speed cap, is served
by a later line first), and the search then often ends at ``T_lead = T``, a gentle lead axis, where
the minimum of the larger peak lies at a faster lead with up to 4 m/s^2 less on the held axis
(measured on the 0.87x DART run). The exact minimum (the crossing of the two peaks, falling and
rising in ``T_lead``) was tried: 20x cheaper again, but in DART at 0.87x the faster lead axis
(sagittal peaks 11.6 instead of 9.7 m/s^2) costs one fallback sample at touch-down; the gentle
lead is kept.

Distances in the stance foot's frame (yaw 0) [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .swing_profile import Profile, bang_bang, golden_min, min_accel, min_time
from .swing_route import CROSSING_CLEARANCE, held_axis

#: tolerance of the crossing search, on the argument (m/s) and on the terms' difference (m/s^2):
#: far below a sample's resolution, and reached in about ten evaluations
X_TOL, F_TOL = 1e-10, 1e-10
#: the crossing search's iteration limit (regula falsi with the Illinois correction converges
#: superlinearly; bisection steps take over where a term is infinite)
MAX_ITER = 60
#: golden-section iterations of the lead axis's time (as the nested searches had)
LEAD_TIME_ITER = 16


def minimax_crossing(terms: Callable[[float], tuple[float, float]], lo: float, hi: float,
                     x_tol: float = X_TOL, f_tol: float = F_TOL) -> tuple[float, float]:
    """``(x, max(f(x), g(x)))`` at the minimum over ``[lo, hi]`` of ``max(f, g)``, where ``terms(x)
    = (f(x), g(x))``, ``f`` non-increasing and ``g`` non-decreasing there (either may be ``inf``):
    at ``hi`` if ``f`` dominates there, at ``lo`` if ``g`` does, else at their crossing (regula
    falsi with the Illinois correction, bisection where a value is infinite; the best point
    evaluated)."""
    f_hi, g_hi = terms(hi)
    if f_hi >= g_hi or hi <= lo:
        return hi, (g_hi if g_hi > f_hi else f_hi)  # max(f_hi, g_hi)
    f_lo, g_lo = terms(lo)
    if g_lo >= f_lo:
        return lo, g_lo
    cross = _crossing(terms, lo, hi, f_lo - g_lo, f_hi - g_hi, x_tol, f_tol)
    return min((lo, f_lo), cross, (hi, g_hi), key=lambda p: p[1])


def _crossing(terms: Callable[[float], tuple[float, float]], a: float, b: float, da: float, db: float,
              x_tol: float, f_tol: float) -> tuple[float, float]:
    """``(x, max(f(x), g(x)))`` at the crossing ``f = g`` in ``[a, b]`` (``da = f(a) - g(a) > 0 >
    db = f(b) - g(b)``) by regula falsi with the Illinois correction: the better end of the last
    bracket (or the point where the two agree to ``f_tol``)."""
    best = None
    kept = 0  # +1: a moved last time, -1: b did (Illinois: halve the value of the end kept twice)
    for _ in range(MAX_ITER):
        if b - a <= x_tol:
            break
        x = b - db * (b - a) / (db - da) if math.isfinite(da) and math.isfinite(db) else 0.5 * (a + b)
        if not a < x < b:
            x = 0.5 * (a + b)
        fx, gx = terms(x)
        c = max(fx, gx)
        if best is None or c < best[1]:
            best = (x, c)
        diff = fx - gx
        if math.isfinite(c) and abs(diff) <= f_tol * max(1.0, c):
            return x, c
        if diff > 0.0:
            a, da = x, diff
            if kept == 1:
                db *= 0.5
            kept = 1
        else:
            b, db = x, diff
            if kept == -1:
                da *= 0.5
            kept = -1
    return best if best is not None else (b, max(terms(b)))


@dataclass(frozen=True)
class Gate:
    """One corner pass, per axis: the lead axis ``d_lead`` [m] to the target from ``v_lead`` [m/s],
    the corner's line ``x_line`` [m] along it; the held axis ``d1`` [m] to the corner's coordinate
    and ``d2`` [m] to the target from ``v_held`` [m/s]; ``T`` [s] to rest, ``accel`` [m/s^2] and
    ``cap`` [m/s] per axis. Displacements from the swing foot's position."""

    d_lead: float
    v_lead: float
    x_line: float
    d1: float
    d2: float
    v_held: float
    T: float
    accel: float
    cap: float

    @property
    def sgn(self) -> float:
        """Direction of the held axis's crossing of the band (+1 / -1)."""
        return 1.0 if self.d2 >= self.d1 else -1.0

    def corner_speed_max(self, t_c: float) -> float:
        """The interval of speeds [m/s] at the corner's coordinate is ``[0, this]``: under the cap,
        with no swing outward first to come back faster (a lateral excursion of up to 10 cm that
        the reach box cannot count on; up to the corner the held axis only accelerates towards it),
        and not above what the rest of the way can use."""
        if not t_c > 0.0:
            return 0.0
        T2, s = self.T - t_c, self.sgn
        # max(min(min(cap, x), y), 0.0) written as the builtins' comparisons (see swing_profile)
        x = 2.0 * abs(self.d2 - self.d1) / T2 + abs(self.v_held)
        vmax = x if x < self.cap else self.cap
        y = 2.0 * s * self.d1 / t_c - s * self.v_held
        vmax = y if y < vmax else vmax
        return 0.0 if 0.0 > vmax else vmax

    def held_terms(self, t_c: float, v_c: float) -> tuple[float, float]:
        """Peak accelerations [m/s^2] of the held axis to the corner's coordinate at ``t_c`` [s]
        at the speed ``v_c`` [m/s] (non-increasing in it) and from there to the target at rest."""
        s = self.sgn
        return (min_accel(self.d1, self.v_held, s * v_c, t_c, self.cap),
                min_accel(self.d2 - self.d1, s * v_c, 0.0, self.T - t_c, self.cap))

    def held_cost(self, t_c: float) -> tuple[float, float]:
        """(peak [m/s^2], speed at the corner [m/s]) of the gentlest held-axis profile through the
        corner's line at ``t_c`` [s] (``inf`` with too little time left after it)."""
        T2 = self.T - t_c
        if T2 <= 1e-9:
            return math.inf, 0.0
        vmax = self.corner_speed_max(t_c)
        # the second term is non-decreasing above its own minimum, the constant deceleration's speed
        v_low = 2.0 * abs(self.d2 - self.d1) / T2  # min(max(min(., cap), 0.0), vmax)
        v_low = self.cap if self.cap < v_low else v_low
        v_low = 0.0 if 0.0 > v_low else v_low
        v_low = vmax if vmax < v_low else v_low
        v_c, peak = minimax_crossing(lambda v: self.held_terms(t_c, v), v_low, vmax)
        return peak, v_c

    def lead_profile(self, T_lead: float) -> Profile:
        return bang_bang(self.d_lead, self.v_lead, 0.0, T_lead, self.accel, self.cap)

    def cost(self, T_lead: float) -> float:
        """The larger peak acceleration [m/s^2] of the two axes for a lead arriving at rest after
        ``T_lead`` [s] (the held axis's at the instant the lead passes the line)."""
        p = self.lead_profile(T_lead)
        t_c = p.time_to(self.x_line)
        return max(p.peak_accel, math.inf if t_c is None else self.held_cost(t_c)[0])

    def lead_time_min(self) -> float:
        """The shortest ``T_lead`` [s] under the limit (at most ``T``)."""
        return max(min(min_time(self.d_lead, self.v_lead, 0.0, self.accel, self.cap), self.T), 1e-6)

    def best_lead_time(self) -> tuple[float, float]:
        """``(T_lead [s], cost [m/s^2])`` of the pass: a golden-section search of :meth:`cost` (see
        the module docstring: not always its minimum)."""
        return golden_min(self.cost, self.lead_time_min(), self.T, LEAD_TIME_ITER)


def gate_of(pos: np.ndarray, vel: np.ndarray, target: np.ndarray, stance: np.ndarray, corner: tuple[float, float],
            foot_length: float, foot_width: float, T: float, accel: float, cap: float) -> tuple[int, Gate] | None:
    """``(lead axis, Gate)`` of a swing from ``pos`` at ``vel`` past ``corner`` to ``target`` in
    ``T`` [s]; None where the geometry is not of this kind (no held axis, the foot past the line,
    moving away from the target along the lead axis, or no time)."""
    e = (foot_length + CROSSING_CLEARANCE, foot_width + CROSSING_CLEARANCE)
    h = held_axis(pos, target, stance, corner, foot_length, foot_width)
    if h is None:
        return None
    lead = 1 - h
    d_lead = float(target[lead] - pos[lead])
    out = 1.0 if corner[lead] > stance[lead] else -1.0
    # the lead line: the corner's, or a target's within the clearance of the sole (reached at rest
    # first: the held axis then crosses the band with the soles edge to edge); 1 nm short of it,
    # which the lead profile reaches despite rounding
    line = out * (min(e[lead], out * float(target[lead] - stance[lead])) - 1e-9)
    x_line = line + float(stance[lead]) - float(pos[lead])
    if out * d_lead <= 0.0 or out * x_line <= 0.0 or T <= 0.0:
        return None
    return lead, Gate(d_lead, float(vel[lead]), x_line, corner[h] - float(pos[h]), float(target[h] - pos[h]),
                      float(vel[h]), T, accel, cap)


def gated_profiles(
    pos: np.ndarray, vel: np.ndarray, target: np.ndarray, stance: np.ndarray, corner: tuple[float, float],
    foot_length: float, foot_width: float, T: float, accel: float, cap: float, strict: bool = True,
) -> list[Profile] | None:
    """Per-axis (x, y) profiles past one ``corner`` of the inflated stance sole without stopping
    there, the gentlest of the :class:`Gate` (the path rounds the corner outward: it is on or
    outside both of the corner's lines). Where no speed at the corner keeps both under ``accel``
    [m/s^2] (the target is beyond the reach), None if ``strict``, else the held axis stops at the
    corner's line at ``t_c`` and goes on from rest. None where the geometry is not of this kind
    (:func:`gate_of`; the caller then stops at the corner)."""
    g = gate_of(pos, vel, target, stance, corner, foot_length, foot_width, T, accel, cap)
    if g is None:
        return None
    lead, gate = g
    T_lead, _ = gate.best_lead_time()
    lp = gate.lead_profile(T_lead)
    t_c = lp.time_to(gate.x_line)
    if t_c is None:
        return None
    s, d1, d2, v_h = gate.sgn, gate.d1, gate.d2, gate.v_held
    # the held axis's own profile, where it stays outside until t_c, is the gentler one
    free = bang_bang(d2, v_h, 0.0, T, accel, cap)
    if (free.state(t_c)[0] - d1) * s <= 0.0 and free.peak_accel <= accel * (1.0 + 1e-9):
        return _ordered(lead, lp, free)
    vc_peak, vc = gate.held_cost(t_c)
    if vc_peak > accel * (1.0 + 1e-9):  # the corner cannot be passed at speed in time: stop at it
        if strict:
            return None
        vc = 0.0
    a_seg = bang_bang(d1, v_h, s * vc, t_c, accel, cap)
    b_seg = bang_bang(d2 - d1, s * vc, 0.0, T - t_c, accel, cap)
    return _ordered(lead, lp, Profile(a_seg.v0, (*a_seg.segments, *b_seg.segments)))


def _ordered(lead: int, lead_profile: Profile, held_profile: Profile) -> list[Profile]:
    return [lead_profile, held_profile] if lead == 0 else [held_profile, lead_profile]
