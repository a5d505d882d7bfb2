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
:func:`lines_between`, :func:`first_at_least`), and the chosen ``lambda`` is then checked with
the exact ``F^k`` of the QP that will be solved (the same model); where the check fails (the
bend, or the sub-region cut to the swing's reach at that timing), a short exact scan and a
bisection find the interval's end. The selection rule stays lexicographic (:mod:`ismpc_core.controller`):

1. a sub-region feasible at the planned timing: the paper's rule, timing unchanged;
2. otherwise the highest priority with a non-empty ``I_nu``, then the smallest shortening, then
   the largest max-min distance to the ``F^k`` boundary at that ``lambda``;
3. otherwise the fallback QPs.

The required margin (distance of the DCM inside ``F^k`` at the chosen ``lambda``) is
``TIMING_MARGIN`` when the sub-region allows it, else half of the best it allows: the chosen
touch-down is not on the boundary, where the next sample's solver tolerance would decide.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from .feasibility import AxisFeasibility

#: wanted distance of the DCM inside F^k at the adapted timing [m]
TIMING_MARGIN = 1.0e-3
#: a sub-region whose predicted best margin is below -PREDICTION_SLACK is not tried [m]
PREDICTION_SLACK = 2.0e-4
#: the touch-down is never moved closer to now than this [s]
MIN_TIME_LEFT = 0.02
#: exact evaluations of one sub-region's admissible interval when the affine prediction fails its
#: check, then bisection steps for the first point with the margin aimed at
SCAN_POINTS = 12
BISECTIONS = 6


@dataclass(frozen=True)
class Line:
    """``a + b t`` for ``t`` in [0, 1] between two evaluation nodes [m]."""

    a: float
    b: float

    def at(self, t: float) -> float:
        return self.a + self.b * t


def region_bounds_lines(
    f0: tuple[AxisFeasibility, AxisFeasibility], f1: tuple[AxisFeasibility, AxisFeasibility],
    k_bounds: tuple[float, float, float, float], u: tuple[float, float],
) -> list[Line]:
    """The four margins ``u_x - x_u^m, x_u^M - u_x, u_y - y_u^m, y_u^M - u_y`` of the DCM ``u`` in
    ``F^k(K)`` as lines in ``t`` between node 0 (``f0``) and node 1 (``f1``), the axes'
    feasibility data at the two timings; ``K``'s box ``k_bounds`` = (x0, x1, y0, y1) [m].

    ``F^k``'s bounds are ``base + c1 k`` (``c1 >= 0``: :class:`AxisFeasibility`), each affine in
    ``lambda``, so linear interpolation in ``t = (lambda - lambda_0) / (lambda_1 - lambda_0)``."""
    out: list[Line] = []
    for axis in (0, 1):
        a, b = f0[axis], f1[axis]
        k0, k1 = k_bounds[2 * axis], k_bounds[2 * axis + 1]
        lo0, lo1 = a.base_min + min(a.c1 * k0, a.c1 * k1), b.base_min + min(b.c1 * k0, b.c1 * k1)
        hi0, hi1 = a.base_max + max(a.c1 * k0, a.c1 * k1), b.base_max + max(b.c1 * k0, b.c1 * k1)
        out.append(Line(u[axis] - lo0, lo0 - lo1))
        out.append(Line(hi0 - u[axis], hi1 - hi0))
    return out


def best_margin(lines: list[Line], t_hi: float = 1.0) -> tuple[float, float]:
    """``(max over t in [0, t_hi] of min_i line_i(t), the t where it is reached)``: the margin is
    concave piecewise linear in ``t``, so its maximum is at an end or where two lines cross."""
    ts = [0.0, t_hi]
    for i, p in enumerate(lines):
        for q in lines[i + 1:]:
            if p.b != q.b:
                t = (q.a - p.a) / (p.b - q.b)
                if 0.0 < t < t_hi:
                    ts.append(t)
    best = max(ts, key=lambda t: (min(l.at(t) for l in lines), -t))
    return min(l.at(best) for l in lines), best


def first_at_least(lines: list[Line], c: float, t_hi: float = 1.0) -> float | None:
    """Smallest ``t`` in [0, t_hi] with every ``line_i(t) >= c`` (None if there is none): each
    line bounds ``t`` from below (rising) or above (falling); ``I_nu`` is their intersection."""
    lo, hi = 0.0, t_hi
    for l in lines:
        if l.b > 0.0:
            lo = max(lo, (c - l.a) / l.b)
        elif l.b < 0.0:
            hi = min(hi, (c - l.a) / l.b)
        elif l.a < c:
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


@dataclass(frozen=True)
class Candidate:
    """One sub-region as the timing search sees it."""

    priority: int
    bounds: tuple[float, float, float, float]  # K_nu's box (or bounding box) (x0, x1, y0, y1) [m]
    #: the swing's route to K_nu needs at least this much time left [s] (see ismpc_core.swing.route_time)
    min_time_left: float = 0.0


@dataclass(frozen=True)
class Exact:
    """The exact F^k margin of one sub-region at one shortening (what the QP will see)."""

    margin: float | None  # [m]; None: the swing cannot reach the sub-region in the time left
    bounds: tuple[float, float, float, float]  # the sub-region as cut to the swing's reach [m]
    axes: tuple[AxisFeasibility, AxisFeasibility]  # both axes' feasibility data at that timing


@dataclass(frozen=True)
class Shortening:
    """The chosen timing: touch-down brought forward by ``delta_t`` [s] for sub-region ``index``."""

    delta_t: float  # [s], > 0
    index: int
    margin: float  # exact margin of the DCM in F^k(K_index) at that timing [m]


@dataclass(frozen=True)
class TimingProblem:
    """Everything the search needs at one sample (built by ``ISMPC.timing_problem``)."""

    candidates: list[Candidate]
    u: tuple[float, float]  # the DCM [m]
    eta: float  # [1/s]
    time_left: float  # to the planned touch-down [s]
    shortest: float  # the earliest touch-down allowed, as time left [s]
    axes_now: tuple[AxisFeasibility, AxisFeasibility]  # feasibility data at the planned timing
    exact: Callable[[int, float], Exact]  # sub-region, shortening [s] -> exact F^k margin

    @property
    def max_shortening(self) -> float:
        """[s]"""
        return self.time_left - self.shortest

    def shortening_bound(self, index: int) -> float:
        """The largest shortening sub-region ``index``'s route allows [s] (< 0: none)."""
        return self.time_left - max(self.shortest, self.candidates[index].min_time_left)

    def solve(self) -> Shortening | None:
        return choose_shortening(self.candidates, self.u, self.eta, self.time_left, self.shortest, self.axes_now,
                                 self.exact)


def choose_shortening(
    candidates: list[Candidate],
    u: tuple[float, float],
    eta: float,
    time_left: float,
    shortest: float,
    axes_now: tuple[AxisFeasibility, AxisFeasibility],
    exact: Callable[[int, float], Exact],
) -> Shortening | None:
    """Rule 2 of the module docstring: the highest priority with a non-empty ``I_nu``, then the
    smallest shortening, then the largest margin. ``time_left`` / ``shortest``: the planned and
    the earliest touch-down as time from now [s]; ``axes_now``: the feasibility data at the planned
    timing; ``exact(nu, delta_t)``: the exact F^k of sub-region ``nu`` touching down ``delta_t``
    earlier. A sub-region is not touched down earlier than its ``min_time_left`` allows. None when
    no sub-region admits a shortening."""
    d_max = time_left - shortest
    if d_max <= 0.0:
        return None
    lam0, lam1 = lam(eta, time_left), lam(eta, shortest)
    axes_short = exact(0, d_max).axes  # the same for every sub-region
    for p in sorted({c.priority for c in candidates}, reverse=True):
        found = [s for s in (_shortening_for(i, c, u, eta, time_left, shortest, (lam0, axes_now), (lam1, axes_short),
                                             exact)
                             for i, c in enumerate(candidates) if c.priority == p) if s is not None]
        if found:
            d_best = min(s.delta_t for s in found)
            near = [s for s in found if s.delta_t <= d_best + 1e-9]
            return max(near, key=lambda s: s.margin)
    return None


def _shortening_for(
    index: int, cand: Candidate, u: tuple[float, float], eta: float, time_left: float, shortest: float,
    node_a: tuple[float, tuple[AxisFeasibility, AxisFeasibility]],
    node_b: tuple[float, tuple[AxisFeasibility, AxisFeasibility]],
    exact: Callable[[int, float], Exact],
) -> Shortening | None:
    """Smallest shortening with sub-region ``index`` (``I_nu``'s end nearest the planned timing).

    Predicted on the affine model between nodes ``(lambda, axes)`` a (the planned timing) and b
    (the shortest), and checked exactly. Where the check fails (the sampled horizon's bend, or the
    sub-region cut to the swing's reach at that timing, which the model does not see), exact
    evaluations decide: ``SCAN_POINTS`` over the admissible interval, then bisection for its first
    point with the margin aimed at."""
    own_shortest = max(shortest, cand.min_time_left)
    if own_shortest >= time_left:
        return None
    lam_a, lam_b = node_a[0], node_b[0]
    t_cap = min(1.0, (lam(eta, own_shortest) - lam_a) / (lam_b - lam_a))  # K_nu's own earliest touch-down

    def shortening(t: float) -> float:
        return max(time_left - time_left_of(eta, lam_a + t * (lam_b - lam_a)), 0.0)

    def margin(t: float) -> float:
        m = exact(index, shortening(t)).margin
        return -math.inf if m is None else m

    lines = region_bounds_lines(node_a[1], node_b[1], cand.bounds, u)
    m_pred, _ = best_margin(lines, t_cap)
    if m_pred < -PREDICTION_SLACK:
        return None
    want = max(min(TIMING_MARGIN, 0.5 * m_pred), 0.0)  # the margin aimed at
    t = first_at_least(lines, want, t_cap)
    if t is not None:
        t = max(t, 1e-6)  # the planned timing itself is infeasible (rule 2 runs only then)
        m = margin(t)
        if m >= 0.5 * want:
            return Shortening(shortening(t), index, m)
    # exact evaluations: the first scan point with the margin aimed at, then bisection before it
    ts = [t_cap * (i + 1) / SCAN_POINTS for i in range(SCAN_POINTS)]
    ms = [margin(x) for x in ts]
    best = max(ms)
    if best < 0.0:
        return None
    want = min(want, 0.5 * best)
    i = next(i for i, m in enumerate(ms) if m >= want)
    lo, hi, m_hi = (ts[i - 1] if i else 0.0), ts[i], ms[i]
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        m = margin(mid)
        if m >= want:
            hi, m_hi = mid, m
        else:
            lo = mid
    return Shortening(shortening(hi), index, m_hi)
