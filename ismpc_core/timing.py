"""Step-timing adaptation chosen jointly with the sub-region (the paper's future work, Sect. VI).

When no sub-region keeps the QP (6) solvable at the planned timing, the running step's single
support may end earlier. With ``t_s`` its touch-down and ``t_k`` now, the decision variable is

    lambda = exp(-eta (t_s - t_k))  in  [lambda_nom, lambda_max],

``lambda_nom`` at the planned touch-down, ``lambda_max`` at the earliest one the robot allows
(the single support lasts at least ``min_single_support``; see :func:`shortest_time_left`).
Shortening by ``Delta`` moves every later ramp of the moving ZMP constraint by ``-Delta`` (later
steps keep their durations): in single support that is the plan's clock read ``Delta`` ahead,
``t_k + Delta``, because every earlier ramp is already complete. Each footstep displacement then
enters the DCM's range with a weight proportional to ``lambda`` (``exp(-eta (t_j - t_k))`` of
its ramp start ``t_j = t_s + ...``, ``docs/timing.md``), so the bounds of ``F^k(K_nu; lambda)``
(Proposition 1) are affine in ``lambda``:

    x_u^m(lambda) = base_m + lambda (a_m + c1' k_lo),    x_u^M(lambda) = base_M + lambda (a_M + c1' k_hi)

exactly in continuous time; the sampled horizon (ZMP samples on the grid, the tail cut at
``T_p``, a footstep entering the preview window) bends them slightly. So the affine model is
built from two exact evaluations (the planned timing and the shortest one), it gives each
sub-region's admissible interval ``I_nu`` in closed form (four linear inequalities,
:func:`region_bounds_lines`, :func:`first_at_least`; where the swing's reach cuts the sub-region,
the model with the cut is evaluated on a grid), and the chosen ``lambda`` is then checked with
the exact ``F^k`` of the QP that will be solved (the same model), and moved back to the earliest
timing the exact check accepts. The selection rule stays lexicographic (:mod:`ismpc_core.controller`):

1. a sub-region feasible at the planned timing: the paper's rule, timing unchanged;
2. otherwise the highest priority with a non-empty ``I_nu``, then the smallest shortening, then
   the largest max-min distance to the ``F^k`` boundary at that ``lambda``;
3. otherwise the fallback QPs.

The required margin (distance of the DCM inside ``F^k`` at the chosen ``lambda``) is
``ISMPCParams.timing_margin`` (1 mm) when the sub-region allows it, else half of the best it allows: the chosen
touch-down is not on the boundary, where the next sample's solver tolerance would decide.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Callable, NamedTuple

import numpy as np

from .feasibility import AxisFeasibility

#: a sub-region whose predicted best margin is below -PREDICTION_SLACK is not tried [m]
PREDICTION_SLACK = 2.0e-4
#: the touch-down is never moved closer to now than this [s]
MIN_TIME_LEFT = 0.02
#: timings at which the affine model is evaluated per sub-region (vectorised; 1/100 of the range)
PREDICTION_POINTS = 100
#: exact checks of one sub-region's predicted timings before it is given up; then, from the first
#: that passes, steps back (doubling) until one fails and bisections for the earliest that passes
MAX_CHECKS = 4
BACK_OFFS = 4
BISECTIONS = 5
#: the exact rejections of the timing search allow this much for the rounding of their bounds [m]
ROUNDING = 1.0e-9
#: 1..PREDICTION_POINTS: the prediction grid is this times t_cap / PREDICTION_POINTS
_GRID = np.arange(1, PREDICTION_POINTS + 1, dtype=float)


class Line(NamedTuple):
    """``a + b t`` for ``t`` in [0, 1] between two evaluation nodes [m]. The functions below take
    any ``(a, b)`` pairs, and the search's own are plain tuples (it builds a few per sub-region
    and sample: a named tuple costs more to make)."""

    a: float
    b: float

    def at(self, t: float) -> float:
        return self.a + self.b * t


#: ``(a, b)`` of a :class:`Line`, or a Line
LineAB = tuple[float, float]


Bounds = tuple[float, float, float, float]


def region_bounds_lines(
    f0: tuple[AxisFeasibility, AxisFeasibility], f1: tuple[AxisFeasibility, AxisFeasibility],
    k0: Bounds, k1: Bounds, u: tuple[float, float],
) -> list[LineAB]:
    """The four margins ``u_x - x_u^m, x_u^M - u_x, u_y - y_u^m, y_u^M - u_y`` of the DCM ``u`` in
    ``F^k(K)`` as lines in ``t`` between node 0 and node 1: the axes' feasibility data ``f0``,
    ``f1`` and ``K``'s box (x0, x1, y0, y1) ``k0``, ``k1`` [m] at the two timings (the box as cut
    to the swing's reach there).

    ``F^k``'s bounds are ``base + c1 k`` (``c1 >= 0``: :class:`AxisFeasibility`), each affine in
    ``lambda``, so linear interpolation in ``t = (lambda - lambda_0) / (lambda_1 - lambda_0)``
    (the reach cut moves ``K``'s box about linearly in the time left, close to linear in ``t``
    over a step's range)."""
    (ax, ay), (bx, by) = f0, f1
    ux, uy = u
    xa0, xa1, ya0, ya1 = k0
    xb0, xb1, yb0, yb1 = k1
    # min(p, q) and max(p, q) as they choose (q if q < p else p; q if q > p else p), without their calls
    p, q, r, s = ax.c1 * xa0, ax.c1 * xa1, bx.c1 * xb0, bx.c1 * xb1
    lo0, lo1 = ax.base_min + (q if q < p else p), bx.base_min + (s if s < r else r)
    hi0, hi1 = ax.base_max + (q if q > p else p), bx.base_max + (s if s > r else r)
    p, q, r, s = ay.c1 * ya0, ay.c1 * ya1, by.c1 * yb0, by.c1 * yb1
    lo0y, lo1y = ay.base_min + (q if q < p else p), by.base_min + (s if s < r else r)
    hi0y, hi1y = ay.base_max + (q if q > p else p), by.base_max + (s if s > r else r)
    return [(ux - lo0, lo0 - lo1), (hi0 - ux, hi1 - hi0), (uy - lo0y, lo0y - lo1y), (hi0y - uy, hi1y - hi0y)]


def best_margin(lines: list[LineAB], t_hi: float = 1.0) -> tuple[float, float]:
    """``(max over t in [0, t_hi] of min_i line_i(t), the t where it is reached)``: the margin is
    concave piecewise linear in ``t``, so its maximum is at an end or where two lines cross (the
    smallest such ``t`` among equal maxima)."""
    return _best_margin(lines, _crossings(lines), t_hi)


def _crossings(lines: list[LineAB]) -> list[tuple[float, float, float]]:
    """``(t, a, b)`` of every crossing of two lines at ``t > 0``, pair by pair (``a + b t``: one of
    the two): formed once per sub-region, for the margin's maximum over any ``[0, t_hi]``."""
    out = []
    for i, (pa, pb) in enumerate(lines):
        for qa, qb in lines[i + 1:]:
            if pb != qb:
                t = (qa - pa) / (pb - qb)
                if t > 0.0:
                    out.append((t, pa, pb))
    return out


def _best_margin(lines: list[LineAB], crossings: list[tuple[float, float, float]], t_hi: float) -> tuple[float, float]:
    """:func:`best_margin` from the lines' :func:`_crossings`, bit for bit: the same candidates
    (both ends, then the crossings inside, in the same order) and the same ``min`` of the same
    values, but a candidate is not evaluated when it cannot win: the minimum at a crossing is at
    most the crossing lines' value there, and each line only lowers it (a candidate wins only
    with a larger value, or an equal one at a smaller ``t``)."""
    (a0, b0), *rest = lines
    best_v, best_t = -math.inf, 0.0
    for t, pa, pb in ((0.0, a0, b0), (t_hi, a0, b0), *(c for c in crossings if c[0] < t_hi)):
        if pa + pb * t < best_v:
            continue
        v = a0 + b0 * t
        for a, b in rest:
            x = a + b * t
            if x < v:  # (min()'s own comparison)
                v = x
                if v < best_v:
                    break
        if v > best_v or (v == best_v and t < best_t):
            best_v, best_t = v, t
    return best_v, best_t


def first_at_least(lines: list[LineAB], c: float, t_hi: float = 1.0) -> float | None:
    """Smallest ``t`` in [0, t_hi] with every ``line_i(t) >= c`` (None if there is none): each
    line bounds ``t`` from below (rising) or above (falling); ``I_nu`` is their intersection."""
    lo, hi = 0.0, t_hi
    for a, b in lines:
        if b > 0.0:
            x = (c - a) / b
            lo = x if x > lo else lo  # max(lo, x)
        elif b < 0.0:
            x = (c - a) / b
            hi = x if x < hi else hi  # min(hi, x)
        elif a < c:
            return None
    return lo if lo <= hi else None


def shortest_time_left(time_left: float, ss_elapsed: float, min_single_support: float, delta: float) -> float:
    """The earliest touch-down, as time left from now [s]: the single support (``ss_elapsed``
    of it gone) lasts at least ``min_single_support``, and at least ``max(MIN_TIME_LEFT,
    delta)`` remains. Never later than the planned ``time_left``."""
    return min(time_left, max(min_single_support - ss_elapsed, MIN_TIME_LEFT, delta))


def lam(eta: float, time_left: float) -> float:
    """``lambda = exp(-eta (t_s - t_k))`` [-] for ``time_left = t_s - t_k`` [s]."""
    return math.exp(-eta * time_left)


def time_left_of(eta: float, lam_value: float) -> float:
    """Inverse of :func:`lam` [s]."""
    return -math.log(lam_value) / eta


def retimed_swing_clock(phase: float, time_left: float) -> tuple[float, float]:
    """``(elapsed, duration)`` [s] of a swing re-timed at ``phase`` in [0, 1) so that its phase
    stays continuous and reaches 1 after ``time_left``: ``duration = time_left / (1 - phase)``,
    ``elapsed = phase * duration``. The swing keeps its route rules (:mod:`ismpc_core.swing`),
    run on this clock."""
    duration = time_left / max(1.0 - phase, 1e-9)
    return phase * duration, duration


class Reach(NamedTuple):
    """The swing's reach box at time left ``L`` (support frame) [m]: ``centre +- r(L)``, with
    ``r = max(slope L - offset, floor)`` (:func:`ismpc_core.swing.reach_box` on the re-timed
    clock; through the stance sole's corner for a crossing step, ``offset`` its legs up to the last corner)."""

    centre: tuple[float, float]
    slope: float  # [m/s]
    offset: float  # [m]
    floor: float  # [m]

    def radius(self, time_left: float | np.ndarray) -> float | np.ndarray:
        """``r`` [m] at ``time_left`` [s] (a float or an array of them)."""
        return np.maximum(self.slope * time_left - self.offset, self.floor)


class Candidate(NamedTuple):
    """One sub-region as the timing search sees it. (This and the other records of one search are
    named tuples: immutable, and cheaper to make than frozen dataclasses.)"""

    priority: int
    bounds: Bounds  # K_nu's box (or bounding box) (x0, x1, y0, y1) [m]
    #: the swing's route to K_nu needs at least this much time left [s] (see ismpc_core.swing.route_time)
    min_time_left: float = 0.0
    reach: Reach | None = None  # None: not cut to the swing's reach


class Exact(NamedTuple):
    """The exact F^k margin of one sub-region at one shortening (what the QP will see)."""

    margin: float | None  # [m]; None: the swing cannot reach the sub-region in the time left
    bounds: Bounds  # the sub-region as cut to the swing's reach [m]
    axes: tuple[AxisFeasibility, AxisFeasibility]  # both axes' feasibility data at that timing


class Shortening(NamedTuple):
    """The chosen timing: touch-down brought forward by ``delta_t`` [s] for sub-region ``index``."""

    delta_t: float  # [s], > 0
    index: int
    margin: float  # exact margin of the DCM in F^k(K_index) at that timing [m]


@dataclass(eq=False)
class TimingProblem:
    """Everything the search needs at one sample (built by ``ISMPC.timing_problem``; not frozen:
    one is built per search, and a frozen dataclass costs more to make; nothing changes it)."""

    regions: list[tuple[int, Bounds]]  # (priority, box or bounding box) of every sub-region
    candidate_of: Callable[[int], Candidate]  # sub-region -> its route bound and reach (built on demand)
    u: tuple[float, float]  # the DCM [m]
    eta: float  # [1/s]
    time_left: float  # to the planned touch-down [s]
    shortest: float  # the earliest touch-down allowed, as time left [s]
    axes_now: tuple[AxisFeasibility, AxisFeasibility]  # feasibility data at the planned timing
    exact: Callable[[int, float], Exact]  # sub-region, shortening [s] -> exact F^k margin
    axes_at: Callable[[float], tuple[AxisFeasibility, AxisFeasibility]]  # shortening [s] -> F^k data
    min_size: float  # sub-regions cut thinner than this are dropped [m]
    margin: float  # the margin aimed at where the sub-region allows it [m] (ISMPCParams.timing_margin)

    @cached_property
    def candidates(self) -> list[Candidate]:
        return [self.candidate(i) for i in range(len(self.regions))]

    def candidate(self, index: int) -> Candidate:
        """Sub-region ``index`` with its route bound and reach, built once, when first needed."""
        cache = self.__dict__.setdefault("_candidates", {})
        if index not in cache:
            cache[index] = self.candidate_of(index)
        return cache[index]

    @property
    def max_shortening(self) -> float:
        """[s]"""
        return self.time_left - self.shortest

    def shortening_bound(self, index: int) -> float:
        """The largest shortening sub-region ``index``'s route allows [s] (< 0: none)."""
        return self.time_left - max(self.shortest, self.candidate(index).min_time_left)

    def solve(self) -> Shortening | None:
        """Rule 2 of the module docstring: the highest priority with a non-empty ``I_nu``, then
        the smallest shortening, then the largest margin; None when no sub-region admits one."""
        if self.max_shortening <= 0.0:
            return None
        axes_short: list[tuple[AxisFeasibility, AxisFeasibility]] = []  # computed once, when needed
        for p in sorted({q for q, _ in self.regions}, reverse=True):
            found = []
            for i, (q, _) in enumerate(self.regions):
                if q == p:
                    s = _shortening_for(self, i, axes_short)
                    if s is not None:
                        found.append(s)
            if found:
                d_best = min(s.delta_t for s in found)
                near = [s for s in found if s.delta_t <= d_best + 1e-9]
                return max(near, key=lambda s: s.margin)
        return None


def _cut_binds(cand: Candidate, time_left: float) -> bool:
    """True if the swing's reach at ``time_left`` [s] cuts into K_nu's box."""
    if cand.reach is None:
        return False
    rc = cand.reach
    r = max(rc.slope * time_left - rc.offset, rc.floor)  # Reach.radius of one float, without numpy
    x0, x1, y0, y1 = cand.bounds
    return x0 < rc.centre[0] - r or x1 > rc.centre[0] + r or y0 < rc.centre[1] - r or y1 > rc.centre[1] + r


def _cut_keeps_below_slack(
    prob: TimingProblem, cand: Candidate, lines: list[LineAB], t_cap: float,
    ax_b: tuple[AxisFeasibility, AxisFeasibility], time_left_at: Callable[[float], float],
) -> bool:
    """True if the grid of :func:`_shortening_for` (the margins of K_nu cut to the swing's reach,
    :func:`_margins`, at ``PREDICTION_POINTS`` timings in ``(0, t_cap]``) stays below
    ``-PREDICTION_SLACK`` everywhere, shown without evaluating it; False when this bound cannot
    tell (the grid then decides).

    The cut only shrinks K_nu, so a timing's margin is at most that of the uncut ``lines``: the
    timings that can reach ``-PREDICTION_SLACK`` lie in ``[t_J, t_cap]``, ``t_J`` where the uncut
    lines first all reach it (closed form, :func:`first_at_least`; none: the grid stays below).
    Over that range the time left only falls, and the reach radius with it, so every cut box
    there lies in the box cut at ``t_J``'s radius, and the margins with that fixed box bound the
    grid's from above; they are affine in ``t`` (:func:`region_bounds_lines`), and their maximum
    over ``[t_J, t_cap]`` is closed form (:func:`best_margin`). ``ROUNDING`` covers the different
    order of the same operations (1e-17 m here)."""
    t_j = first_at_least(lines, -PREDICTION_SLACK - ROUNDING, t_cap)
    if t_j is None:
        return True
    if cand.reach is None:  # (the grid is then the uncut lines themselves: the grid decides)
        return False
    rc = cand.reach
    r = max(rc.slope * time_left_at(t_j) - rc.offset, rc.floor) + ROUNDING  # Reach.radius, of a float
    x0, x1, y0, y1 = cand.bounds
    box = (max(x0, rc.centre[0] - r), min(x1, rc.centre[0] + r), max(y0, rc.centre[1] - r), min(y1, rc.centre[1] + r))
    if box[0] > box[1] or box[2] > box[3]:
        return True  # every cut box from t_J on is empty: the grid is -inf there
    fixed = [(a + b * t_j, b) for a, b in region_bounds_lines(prob.axes_now, ax_b, box, box, prob.u)]
    return best_margin(fixed, t_cap - t_j)[0] < -PREDICTION_SLACK - ROUNDING


def _margins(
    prob: TimingProblem, cand: Candidate, t: np.ndarray, ax0: tuple[AxisFeasibility, AxisFeasibility],
    ax1: tuple[AxisFeasibility, AxisFeasibility], time_left: np.ndarray,
) -> np.ndarray:
    """Predicted margins [m] of the DCM in F^k(K_nu) at many timings at once: the axes' F^k data
    interpolated linearly in ``t`` between ``ax0`` (t = 0) and ``ax1`` (t = 1), K_nu cut to the
    swing's reach at each ``time_left`` [s]; -inf where the cut leaves nothing.

    With ``c1 >= 0`` at both nodes (as :class:`AxisFeasibility` has it) the interpolated ``c1`` is
    ``>= 0`` too, so the lower bound takes K_nu's lower end and the upper bound its upper end
    wherever the cut leaves a box (``k_lo < k_hi``): the same values as the general
    ``min/max(c1 k_lo, c1 k_hi)``, with fewer array operations."""
    x0, x1, y0, y1 = cand.bounds
    k = [x0, x1, y0, y1]
    valid = None
    if cand.reach is not None:
        rc = cand.reach
        r = rc.radius(time_left)
        k = [np.maximum(x0, rc.centre[0] - r), np.minimum(x1, rc.centre[0] + r),
             np.maximum(y0, rc.centre[1] - r), np.minimum(y1, rc.centre[1] + r)]
        size = max(prob.min_size, 1e-12)
        valid = (k[1] - k[0] >= size) & (k[3] - k[2] >= size)
    m = None
    for axis, (a, b) in enumerate(zip(ax0, ax1)):
        c1 = a.c1 + t * (b.c1 - a.c1)
        k_lo, k_hi = k[2 * axis], k[2 * axis + 1]
        if a.c1 >= 0.0 and b.c1 >= 0.0:
            at_lo, at_hi = c1 * k_lo, c1 * k_hi
        else:
            at_lo, at_hi = np.minimum(c1 * k_lo, c1 * k_hi), np.maximum(c1 * k_lo, c1 * k_hi)
        lo_b = a.base_min + t * (b.base_min - a.base_min) + at_lo
        hi_b = a.base_max + t * (b.base_max - a.base_max) + at_hi
        m_axis = np.minimum(prob.u[axis] - lo_b, hi_b - prob.u[axis])
        m = m_axis if m is None else np.minimum(m, m_axis)
    return m if valid is None else np.where(valid, m, -np.inf)


def _shortening_for(
    prob: TimingProblem, index: int, axes_short: list[tuple[AxisFeasibility, AxisFeasibility]]
) -> Shortening | None:
    """Smallest shortening with sub-region ``index`` (``I_nu``'s end nearest the planned timing).

    The affine model runs between the exact F^k data at the planned and at the shortest timing
    (``axes_short`` caches the latter: one evaluation per search). Where the swing's reach does not
    cut K_nu, ``I_nu``'s end is in closed form (:func:`first_at_least`); where it does, the model
    with the cut is evaluated on ``PREDICTION_POINTS`` timings. The predicted timing is checked
    exactly (then the next predicted ones, ``MAX_CHECKS`` in all); from the first that passes,
    ``BACK_OFFS`` steps back and ``BISECTIONS`` on the exact F^k find the earliest that passes (the
    sampled horizon bends the affine law by up to a millimetre or two)."""
    eta, left, bounds = prob.eta, prob.time_left, prob.regions[index][1]
    if not axes_short:
        axes_short.append(prob.axes_at(prob.max_shortening))
    ax_a, ax_b = prob.axes_now, axes_short[0]
    # quick rejection, before the route and reach are worked out: the cut and the route only
    # shrink K_nu and its timings, so the uncut lines over all timings bound the margin from above
    lines = region_bounds_lines(ax_a, ax_b, bounds, bounds, prob.u)
    # (a line that stays below the slack over [0, 1] decides alone: the margin is the lines' minimum)
    slack = -PREDICTION_SLACK
    for a, b in lines:
        if a < slack and a + b < slack:  # (max(a, a + b) < slack)
            return None
    crossings = _crossings(lines)  # once: the margin's maximum over [0, 1] and over [0, t_cap]
    best = _best_margin(lines, crossings, 1.0)[0]
    if best < -PREDICTION_SLACK:
        return None
    cand = prob.candidate(index)
    own_shortest = max(prob.shortest, cand.min_time_left)
    if own_shortest >= left:
        return None
    exp = math.exp  # (lam, inline)
    lam_a, lam_b = exp(-eta * left), exp(-eta * prob.shortest)
    t_cap = (exp(-eta * own_shortest) - lam_a) / (lam_b - lam_a)
    t_cap = t_cap if t_cap < 1.0 else 1.0  # min(1.0, t_cap)

    def time_left_at(x: float) -> float:
        return time_left_of(eta, lam_a + x * (lam_b - lam_a))

    if t_cap != 1.0:
        best = _best_margin(lines, crossings, t_cap)[0]
    if best < -PREDICTION_SLACK - ROUNDING:
        # no timing within the route's bound reaches a margin of 0 on the uncut lines, so
        # first_at_least finds none, and the grid below (the cut only lowers the margins) would
        # stay below -PREDICTION_SLACK: the same None, without the grid
        return None
    if cand.reach is not None and _cut_keeps_below_slack(prob, cand, lines, t_cap, ax_b, time_left_at):
        # what the grid below would find, without it; and the closed form's timing cannot be
        # taken either: the uncut lines reach want >= 0 there, the cut ones stay below the slack
        # over [t_J, t_cap], so the cut binds there
        return None
    want = max(min(prob.margin, 0.5 * best), 0.0)  # the margin aimed at; accepted from half of it
    t_closed = first_at_least(lines, want, t_cap)
    if t_closed is not None and not _cut_binds(cand, time_left_at(t_closed)):
        tries = [max(t_closed, 1e-6)]  # (t = 0, the planned timing, is infeasible: rule 2 runs)
    else:
        t = _GRID * (t_cap / PREDICTION_POINTS)  # np.linspace(0, t_cap, PREDICTION_POINTS + 1)[1:], bit for bit
        t[-1] = t_cap
        m = _margins(prob, cand, t, ax_a, ax_b, -np.log(lam_a + t * (lam_b - lam_a)) / eta)
        best = float(m.max())
        if best < -PREDICTION_SLACK:
            return None
        want = max(min(prob.margin, 0.5 * best), 0.0)
        tries = [float(t[i]) for i in np.flatnonzero(m >= want)[:MAX_CHECKS]]

    def passes(x: float) -> float | None:  # the exact margin at t = x, if it is accepted
        mx = prob.exact(index, left - time_left_at(x)).margin
        return mx if mx is not None and mx >= 0.5 * want else None

    for x0 in tries:
        hi, m_hi = x0, passes(x0)
        if m_hi is None:
            continue
        step, lo = t_cap / PREDICTION_POINTS, None
        for _ in range(BACK_OFFS):  # step back (doubling) until the exact check fails ...
            x = max(hi - step, 0.0)
            m_x = passes(x) if x > 0.0 else None
            if m_x is None:
                lo = x
                break
            hi, m_hi, step = x, m_x, 2.0 * step
        if lo is not None:  # ... then bisect for the earliest timing that passes
            for _ in range(BISECTIONS):
                x = 0.5 * (lo + hi)
                m_x = passes(x)
                if m_x is None:
                    lo = x
                else:
                    hi, m_hi = x, m_x
        return Shortening(left - time_left_at(hi), index, m_hi)
    return None
