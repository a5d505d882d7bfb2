"""Bounded-acceleration time scaling of one axis of the swing foot (issue #17).

The swing leg's horizontal acceleration shifts the stance CoP (the lead measured 8.9 mm per
m/s^2 in DART): a swing reference that the plant can follow keeps it under a limit ``A``
[m/s^2] (``swing_max_accel``, per axis). Along one axis the profile that reaches a displacement
``d`` [m] in a time ``T`` [s], from a velocity ``v0`` to ``v1`` [m/s], with the smallest peak
acceleration is bang-coast-bang: ``+a`` (or ``-a``), a coast at the speed cap if it binds, then
``-a`` (``+a``). Its ``a`` is in closed form: with ``q = 2 d - T (v0 + v1)``,

    a = (|q| + sqrt(q^2 + T^2 (v0 - v1)^2)) / T^2      (accelerating first iff q >= 0)

and, if its peak speed ``(a T + v0 + v1) / 2`` exceeds the cap ``c``, the trapezoid's
``a = ((c - v0)^2 + (c - v1)^2) / (2 (c T - d))``. Where that ``a`` exceeds ``A``, the profile
is the time-optimal one at ``A`` (it arrives late). The acceleration is piecewise constant, so a
sample's mean acceleration (velocity difference over the sample time) never exceeds ``A``.

Re-planned every sample from the reference's own position and velocity, the profile continues
itself (the rest of a minimum-peak profile is the minimum-peak profile of what is left), so the
reference is the plan; a target moved mid-swing gives a new plan from the current state,
position and velocity continuous.

The reach of an axis in ``T``, ending at rest, from velocity ``v`` at acceleration ``A`` and
cap ``c``: the displacements between ``-D(-v)`` and ``D(v)``, with ``D(v) = A T^2 / 4 + v T / 2
- v^2 / (4 A)`` (full ``+A`` then ``-A``; if its peak ``(A T + v) / 2`` exceeds ``c``: ``c T -
((c - v)^2 + c^2) / (2 A)``): the interval is centred on ``v T / 2``, its half-width is ``A T^2 /
4 - v^2 / (4 A)`` without the cap.

The gated swing and the reach box call these functions some 10^5 times in a DART run's crossing
samples: where ``min``/``max`` of two floats sit in those paths they are written as the
comparisons the builtins make (``max(a, b)`` is ``b if b > a else a``, ``min(a, b)`` is ``b if
b < a else a``: the same result, signed zeros and NaN included, without the builtin's call).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: relative slack of the comparisons with the acceleration limit (rounding of the closed forms)
_REL = 1e-9


@dataclass(frozen=True)
class Profile:
    """Piecewise-constant acceleration from velocity ``v0`` [m/s]: ``segments`` of (duration [s],
    acceleration [m/s^2]); after the last one the axis moves on at its final velocity."""

    v0: float
    segments: tuple[tuple[float, float], ...]

    @property
    def duration(self) -> float:
        return sum(t for t, _ in self.segments)

    @property
    def peak_accel(self) -> float:
        peak = None  # max((abs(a) for t, a in segments if t > 0.0), default=0.0)
        for t, a in self.segments:
            if t > 0.0:
                x = abs(a)
                if peak is None or x > peak:
                    peak = x
        return 0.0 if peak is None else peak

    def state(self, t: float) -> tuple[float, float]:
        """Displacement [m] and velocity [m/s] after ``t`` [s]."""
        p, v = 0.0, self.v0
        for dur, a in self.segments:
            if t <= 0.0:
                break
            h = t if t < dur else dur
            p += v * h + 0.5 * a * h * h
            v += a * h
            t -= h
        if t > 0.0:
            p += v * t
        return p, v

    def time_to(self, x: float) -> float | None:
        """First time [s] at which the displacement reaches ``x`` [m] (None if it never does)."""
        return time_to(self.v0, self.segments, x)


def time_to(v0: float, segments: tuple[tuple[float, float], ...], x: float) -> float | None:
    """:meth:`Profile.time_to` of the profile ``(v0, segments)`` (without building it: the reach
    box evaluates it for several targets every sample)."""
    if x == 0.0:
        return 0.0
    s = 1.0 if x > 0.0 else -1.0
    p, v, t0 = 0.0, v0, 0.0
    for dur, a in (*segments, (math.inf, 0.0)):
        # solve s (p + v h + a h^2 / 2) = s x for the smallest h in [0, dur]
        rem = s * (x - p)
        sv, sa = s * v, s * a
        h = _first_root(0.5 * sa, sv, -rem, dur)
        if h is not None:
            return t0 + h
        if dur == math.inf:
            return None
        p += v * dur + 0.5 * a * dur * dur
        v += a * dur
        t0 += dur
    return None


def _first_root(a: float, b: float, c: float, upper: float) -> float | None:
    """Smallest h in [0, upper] with a h^2 + b h + c >= 0 reached (c <= 0 at h = 0), or None."""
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
    h0, h1 = (-b - r) / (2.0 * a), (-b + r) / (2.0 * a)
    if h1 < h0:  # sorted((h0, h1))
        h0, h1 = h1, h0
    if 0.0 <= h0 <= upper:
        return h0
    if 0.0 <= h1 <= upper:
        return h1
    return None


def _up_accel(d: float, v0: float, v1: float, T: float, cap: float) -> tuple[float, float]:
    """Smallest ``a`` [m/s^2] of the accelerate-coast-decelerate profile (peak speed ``vp``,
    returned too) from v0 to v1 covering ``d`` in ``T``; ``inf`` if the cap forbids it."""
    q = 2.0 * d - T * (v0 + v1)
    a = (q + math.sqrt(q * q + T * T * (v0 - v1) ** 2)) / (T * T)
    vp = 0.5 * (a * T + v0 + v1)
    if vp > cap:
        den = 2.0 * (cap * T - d)
        if den <= 0.0:
            return math.inf, cap
        a, vp = ((cap - v0) ** 2 + (cap - v1) ** 2) / den, cap
    return a, vp


def min_accel(d: float, v0: float, v1: float, T: float, cap: float = math.inf) -> float:
    """Smallest peak acceleration [m/s^2] that covers ``d`` [m] in ``T`` [s] from ``v0`` to ``v1``
    [m/s] with the speed under ``cap`` (``inf`` if none does)."""
    if T <= 0.0:
        return 0.0 if d == 0.0 and v0 == v1 else math.inf
    v0, v1 = _clip(v0, cap), _clip(v1, cap)
    if 2.0 * d - T * (v0 + v1) >= 0.0:
        return _up_accel(d, v0, v1, T, cap)[0]
    return _up_accel(-d, -v0, -v1, T, cap)[0]


def _clip(v: float, cap: float) -> float:
    lo = -cap  # min(max(v, -cap), cap)
    v = lo if lo > v else v
    return cap if cap < v else v


def _segments(s: float, a: float, vp: float, v0: float, v1: float, T: float) -> tuple[tuple[float, float], ...]:
    """The three segments of a profile accelerating first (in the direction ``s``)."""
    if a <= 1e-12:
        return ((T, 0.0),)
    t1, t2 = (vp - v0) / a, (vp - v1) / a
    t1, t2 = (0.0 if 0.0 > t1 else t1), (0.0 if 0.0 > t2 else t2)  # max(., 0.0)
    coast = T - t1 - t2
    return ((t1, s * a), (0.0 if 0.0 > coast else coast, 0.0), (t2, -s * a))


def _fastest(d: float, v0: float, v1: float, accel: float, cap: float) -> tuple[tuple[float, float], ...]:
    """Time-optimal segments at ``accel`` (and the cap) from v0 to v1 over ``d``."""
    best: tuple[float, tuple[tuple[float, float], ...]] | None = None
    for s in (1.0, -1.0):
        dd, u0, u1 = s * d, s * v0, s * v1
        disc = 2.0 * u0 * u0 + 2.0 * u1 * u1 + 4.0 * accel * dd
        if disc < 0.0:
            continue
        T = (-(u0 + u1) + math.sqrt(disc)) / accel
        vp = 0.5 * (accel * T + u0 + u1)
        if T < 0.0 or vp < (u1 if u1 > u0 else u0) - 1e-9:  # max(u0, u1)
            continue
        if vp > cap:
            t1, t2 = (cap - u0) / accel, (cap - u1) / accel
            coast = (dd - (2.0 * cap * cap - u0 * u0 - u1 * u1) / (2.0 * accel)) / cap
            if coast < 0.0:
                continue
            segs, T = ((t1, s * accel), (coast, 0.0), (t2, -s * accel)), t1 + coast + t2
        else:
            r0, r1 = vp - u0, vp - u1  # max(., 0.0) of each
            segs = (((0.0 if 0.0 > r0 else r0) / accel, s * accel), ((0.0 if 0.0 > r1 else r1) / accel, -s * accel))
        if best is None or T < best[0]:
            best = (T, segs)
    assert best is not None, "a double integrator reaches any state"
    return best[1]


def bang_bang(d: float, v0: float, v1: float, T: float, accel: float, cap: float = math.inf) -> Profile:
    """The minimum-peak-acceleration profile over ``d`` [m] in ``T`` [s] from ``v0`` to ``v1``
    [m/s], speed under ``cap``; where that peak exceeds ``accel`` [m/s^2], the time-optimal
    profile at ``accel`` (longer than ``T``)."""
    v0c, v1c = _clip(v0, cap), _clip(v1, cap)
    if T > 0.0:
        s = 1.0 if 2.0 * d - T * (v0c + v1c) >= 0.0 else -1.0
        a, vp = _up_accel(s * d, s * v0c, s * v1c, T, cap)
        if a <= accel * (1.0 + _REL):
            return Profile(v0c, _segments(s, a, vp, s * v0c, s * v1c, T))
    if d == 0.0 and v0c == 0.0 and v1c == 0.0:
        return Profile(0.0, ())
    return Profile(v0c, _fastest(d, v0c, v1c, accel, cap))


def fastest_to_rest(d: float, v0: float, accel: float,
                    cap: float = math.inf) -> tuple[float, tuple[tuple[float, float], ...]]:
    """``(v0, segments)`` of ``bang_bang(d, v0, 0.0, 0.0, accel, cap)``, the time-optimal profile to
    rest ``d`` [m] away, without building the :class:`Profile` (the same floats)."""
    v0c = _clip(v0, cap)
    if d == 0.0 and v0c == 0.0:
        return 0.0, ()
    return v0c, _fastest(d, v0c, 0.0, accel, cap)


def min_time(d: float, v0: float, v1: float, accel: float, cap: float = math.inf) -> float:
    """Shortest time [s] over ``d`` [m] from ``v0`` to ``v1`` [m/s] at ``accel`` [m/s^2] and
    the speed ``cap``."""
    if d == 0.0 and v0 == 0.0 and v1 == 0.0:
        return 0.0
    return sum(t for t, _ in _fastest(d, _clip(v0, cap), _clip(v1, cap), accel, cap))


def _reach_up(v: float, T: float, accel: float, cap: float) -> float:
    """The farthest displacement [m] in the direction of +v reached at rest in ``T``."""
    vp = 0.5 * (accel * T + v)
    if vp > cap:
        return cap * T - ((cap - v) ** 2 + cap * cap) / (2.0 * accel)
    return accel * T * T / 4.0 + v * T / 2.0 - v * v / (4.0 * accel)


def reach_interval(v: float, T: float, accel: float, cap: float = math.inf) -> tuple[float, float]:
    """Displacements [m] an axis moving at ``v`` [m/s] can reach and stop at within ``T`` [s]
    (acceleration up to ``accel`` [m/s^2], speed up to ``cap``); where it cannot stop in ``T``,
    its stopping point."""
    v = _clip(v, cap)
    if T <= 0.0 or abs(v) >= accel * T:
        stop = v * abs(v) / (2.0 * accel)
        return stop, stop
    return -_reach_up(-v, T, accel, cap), _reach_up(v, T, accel, cap)


def reach_end(v: float, T: float, accel: float, cap: float, upper: bool) -> float:
    """One end of :func:`reach_interval` (the upper one if ``upper``), the same float."""
    v = _clip(v, cap)
    if T <= 0.0 or abs(v) >= accel * T:
        return v * abs(v) / (2.0 * accel)
    return _reach_up(v, T, accel, cap) if upper else -_reach_up(-v, T, accel, cap)


def golden_min(f, lo: float, hi: float, iters: int = 24) -> tuple[float, float]:
    """``(x, f(x))`` near the minimum of a unimodal ``f`` on [lo, hi] (golden-section search; the
    ends are candidates too)."""
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    best = min(((lo, f(lo)), (hi, f(hi))), key=lambda p: p[1])
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    mid = (c, fc) if fc <= fd else (d, fd)
    return min((best, mid), key=lambda p: p[1])
