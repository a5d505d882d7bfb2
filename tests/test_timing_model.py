"""The step-timing search's fast paths compute what the straightforward computations do.

- :class:`ismpc_core.timing_model.ShiftedFeasibility` (the exact F^k data at another timing,
  with the timing-independent parts formed once per sample and each ramp's weight in closed form)
  against ``AxisFeasibility.from_dcm_row(Horizon.dcm_row(...))`` and against the QP's own model
  (``AxisModel`` at the shifted plan clock), on sampled single-support states and shortenings at
  and around the duration bounds (the planned timing, the shortest one, a sampling period inside);
- the predicted margins (``timing._margins``, which drops the min/max of ``c1 k`` when ``c1 >= 0``)
  against the general formula, and ``timing.best_margin`` against a dense scan and, bit for bit,
  against the straightforward scan it prunes;
- the reach-cut bound (``timing._cut_keeps_below_slack``) against the 100-point grid it saves, with
  the grid's maximum placed at and around ``-PREDICTION_SLACK``;
- the controller's kept windows (``ShiftedFeasibility(windows=...)``) against a model formed afresh.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from ismpc_core import ISMPCParams
from ismpc_core.feasibility import AxisFeasibility
from ismpc_core.timing import (_GRID, PREDICTION_POINTS, PREDICTION_SLACK, Candidate, Line, Reach,
                               _cut_keeps_below_slack, _margins, best_margin, region_bounds_lines, time_left_of)

from helpers import box_centre, mpc_at

P = ISMPCParams(timing_adaptation=True)
TOL = 1e-12  # m (the fast path sums in another order: a few ULP)

ss_sample = st.builds(lambda n, j: 100 * n + j, st.integers(1, 6), st.integers(0, 69))


def _fields(a: AxisFeasibility) -> tuple[float, float, float]:
    return a.base_min, a.base_max, a.c1


def _problem(k: int, vel: tuple[float, float]):
    mpc = mpc_at(P, k, mode="nonconvex")
    c = box_centre(mpc)
    it = mpc.prepare([c[0], c[1], P.com_height], [vel[0], vel[1], 0.0], c)
    return mpc, it, mpc.timing_problem(it, ())


#: where in [0, max shortening] the evaluation is: at and around both ends, or anywhere
where_st = st.one_of(st.sampled_from(["0", "delta", "max-delta", "max"]), st.floats(0.0, 1.0))


@given(k=ss_sample, vel=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)), where=where_st)
def test_the_shifted_model_equals_the_horizon_row_and_the_qp_model(k, vel, where):
    mpc, it, prob = _problem(k, vel)
    assume(prob is not None and prob.max_shortening > 0.0)
    dmax, delta = prob.max_shortening, P.sampling_time
    d = {"0": 0.0, "delta": min(delta, dmax), "max-delta": max(dmax - delta, 0.0), "max": dmax}.get(where)
    d = where * dmax if d is None else d
    st_ = mpc.state
    t_plan = mpc.time + (st_.clock_shift + d)
    fast = mpc._shifted_feasibility(it, dmax).at(t_plan)
    row = mpc._axis_feasibility_at(it, t_plan)  # Horizon.dcm_row + AxisFeasibility.from_dcm_row
    _, models = mpc._models_at(it.n, t_plan, it.stance, it.zmp)  # what the QP at that timing is built from
    qp = tuple(AxisFeasibility.from_model(m) for m in models)
    for a in (0, 1):
        for x, y, z in zip(_fields(fast[a]), _fields(row[a]), _fields(qp[a])):
            assert abs(x - y) <= TOL and abs(x - z) <= TOL, (a, x, y, z)


@given(k=ss_sample, vel=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
       ds=st.lists(st.floats(0.0, 1.0), min_size=2, max_size=6))
def test_one_shifted_model_serves_every_timing_of_the_search(k, vel, ds):
    """The window and the per-decision-set data formed for the whole range are right at each
    timing evaluated in turn (the decision set changes when a footstep enters the preview)."""
    mpc, it, prob = _problem(k, vel)
    assume(prob is not None and prob.max_shortening > 0.0)
    model = mpc._shifted_feasibility(it, prob.max_shortening)
    for f in ds + [1.0, 0.0]:
        t_plan = mpc.time + (mpc.state.clock_shift + f * prob.max_shortening)
        fast, row = model.at(t_plan), mpc._axis_feasibility_at(it, t_plan)
        for a in (0, 1):
            assert max(abs(x - y) for x, y in zip(_fields(fast[a]), _fields(row[a]))) <= TOL


def _axis_st():
    return st.builds(lambda lo, w, c1: AxisFeasibility(lo, lo + w, c1), st.floats(-0.3, 0.3), st.floats(0.0, 0.2),
                     st.one_of(st.just(0.0), st.floats(0.0, 0.3)))


class _Prob:
    def __init__(self, u):
        self.u, self.min_size = u, P.min_region_size


@given(a0=st.tuples(_axis_st(), _axis_st()), a1=st.tuples(_axis_st(), _axis_st()),
       box=st.tuples(st.floats(-0.3, 0.3), st.floats(0.0, 0.3), st.floats(-0.3, 0.3), st.floats(0.0, 0.3)),
       reach=st.one_of(st.none(), st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.1, 3.0),
                                           st.floats(0.0, 0.3))),
       u=st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)))
def test_predicted_margins_equal_the_general_formula(a0, a1, box, reach, u):
    """``c1 >= 0`` at both nodes (0 included): the fast path is the min/max formula, bit for bit."""
    bounds = (box[0], box[0] + box[1], box[2], box[2] + box[3])
    rc = None if reach is None else Reach((reach[0], reach[1]), reach[2], reach[3], 0.5 * P.min_region_size)
    cand = Candidate(0, bounds, 0.0, rc)
    t = np.linspace(0.0, 1.0, 101)[1:]
    left = 0.6 - 0.5 * t
    fast = _margins(_Prob(u), cand, t, a0, a1, left)
    # the general formula
    k = [np.full_like(t, b) for b in bounds]
    valid = np.ones_like(t, dtype=bool)
    if rc is not None:
        r = rc.radius(left)
        k = [np.maximum(bounds[0], rc.centre[0] - r), np.minimum(bounds[1], rc.centre[0] + r),
             np.maximum(bounds[2], rc.centre[1] - r), np.minimum(bounds[3], rc.centre[1] + r)]
        valid = (k[1] - k[0] >= P.min_region_size) & (k[3] - k[2] >= P.min_region_size)
    m = np.full_like(t, np.inf)
    for axis, (a, b) in enumerate(zip(a0, a1)):
        c1 = a.c1 + t * (b.c1 - a.c1)
        lo = a.base_min + t * (b.base_min - a.base_min) + np.minimum(c1 * k[2 * axis], c1 * k[2 * axis + 1])
        hi = a.base_max + t * (b.base_max - a.base_max) + np.maximum(c1 * k[2 * axis], c1 * k[2 * axis + 1])
        m = np.minimum(m, np.minimum(u[axis] - lo, hi - u[axis]))
    assert np.array_equal(fast, np.where(valid, m, -np.inf))


@given(lines=st.lists(st.tuples(st.floats(-0.05, 0.05), st.floats(-0.1, 0.1)), min_size=1, max_size=4),
       t_hi=st.one_of(st.just(1.0), st.floats(1e-3, 1.0)))
def test_best_margin_is_the_maximum_of_the_lines_minimum(lines, t_hi):
    ls = [Line(a, b) for a, b in lines]
    v, t = best_margin(ls, t_hi)
    assert 0.0 <= t <= t_hi
    assert v == min(ln.at(t) for ln in ls)
    scan = np.linspace(0.0, t_hi, 2001)
    dense = np.min([a + b * scan for a, b in lines], axis=0)
    assert v >= dense.max() - 1e-12


def _best_margin_reference(lines, t_hi):
    """The straightforward scan the pruned ``best_margin`` replaced: both ends and every crossing
    inside, each evaluated on every line."""
    ts = [0.0, t_hi]
    for i, (pa, pb) in enumerate(lines):
        for qa, qb in lines[i + 1:]:
            if pb != qb:
                t = (qa - pa) / (pb - qb)
                if 0.0 < t < t_hi:
                    ts.append(t)
    best_v, best_t = -math.inf, 0.0
    for t in ts:
        v = min([a + b * t for a, b in lines])
        if v > best_v or (v == best_v and t < best_t):
            best_v, best_t = v, t
    return best_v, best_t


#: line coefficients: a few values (equal slopes, lines through one point, equal maxima: the ties) or any
_coef = st.one_of(st.sampled_from([-0.02, -0.01, 0.0, 0.01, 0.02]), st.floats(-0.05, 0.05))


@given(lines=st.lists(st.tuples(_coef, _coef), min_size=1, max_size=5),
       t_hi=st.one_of(st.sampled_from([1.0, 0.5, 1e-3]), st.floats(1e-3, 1.0)))
def test_best_margin_skips_only_candidates_that_cannot_win(lines, t_hi):
    """The pruned search returns the straightforward scan's (value, t), bit for bit (ties included)."""
    v, t = best_margin(lines, t_hi)
    rv, rt = _best_margin_reference(lines, t_hi)
    assert (v, t) == (rv, rt)
    assert math.copysign(1.0, v) == math.copysign(1.0, rv) and math.copysign(1.0, t) == math.copysign(1.0, rt)


class _CutProb(_Prob):
    def __init__(self, u, axes_now):
        super().__init__(u)
        self.axes_now = axes_now


ETA = P.eta


def _grid_max(prob, cand, a0, a1, t_cap, lam_a, lam_b):
    """What ``_shortening_for``'s reach-cut grid finds: its largest predicted margin [m]."""
    t = _GRID * (t_cap / PREDICTION_POINTS)
    t[-1] = t_cap
    return float(_margins(prob, cand, t, a0, a1, -np.log(lam_a + t * (lam_b - lam_a)) / ETA).max())


@settings(max_examples=150)
@given(a0=st.tuples(_axis_st(), _axis_st()), a1=st.tuples(_axis_st(), _axis_st()),
       box=st.tuples(st.floats(-0.3, 0.3), st.floats(0.02, 0.3), st.floats(-0.3, 0.3), st.floats(0.02, 0.3)),
       reach=st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.5, 3.0), st.floats(0.0, 0.5)),
       uy=st.floats(-0.05, 0.05), left=st.floats(0.1, 0.7), short=st.floats(0.02, 1.0), t_cap=st.floats(0.05, 1.0),
       delta=st.one_of(st.sampled_from([-1e-6, -1e-9, 0.0, 1e-9, 1e-6]), st.floats(-1e-3, 1e-3)))
def test_the_reach_cut_bound_rejects_only_what_the_grid_rejects(a0, a1, box, reach, uy, left, short, t_cap, delta):
    """``_cut_keeps_below_slack`` (lines with the box cut at the radius where the uncut lines first
    reach ``-PREDICTION_SLACK``) says "below" only where the 100-point grid stays below
    ``-PREDICTION_SLACK`` too, so the search drops the same sub-regions without the grid. The DCM's x
    is placed so that the grid's maximum is ``-PREDICTION_SLACK + delta``: at and around the bound
    (its y within ``uy`` of the middle of F^k's y range at the planned timing, so that one can)."""
    bounds = (box[0], box[0] + box[1], box[2], box[2] + box[3])
    y = a0[1]
    uy += 0.5 * (y.base_min + y.c1 * bounds[2] + y.base_max + y.c1 * bounds[3])
    rc = Reach((reach[0], reach[1]), reach[2], reach[3], 0.5 * P.min_region_size + 1e-9)
    cand = Candidate(0, bounds, 0.0, rc)
    shortest = short * left
    lam_a, lam_b = math.exp(-ETA * left), math.exp(-ETA * shortest)
    assume(lam_b > lam_a)
    target = -PREDICTION_SLACK + delta

    def g(ux):
        return _grid_max(_CutProb((ux, uy), a0), cand, a0, a1, t_cap, lam_a, lam_b)

    xs = np.linspace(-0.6, 0.6, 121)
    above = [x for x in xs if g(x) >= target]
    assume(above)  # some DCM reaches the target: find where the grid's maximum crosses it
    lo, hi = above[0] - 0.01, above[0]  # g(lo) < target (or -inf), g(hi) >= target
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if g(mid) >= target else (mid, hi)
    for ux in (lo, hi):
        prob = _CutProb((ux, uy), a0)
        lines = region_bounds_lines(a0, a1, bounds, bounds, prob.u)
        below = _cut_keeps_below_slack(prob, cand, lines, t_cap, a1,
                                       lambda x: time_left_of(ETA, lam_a + x * (lam_b - lam_a)))
        event(f"bound says below: {below}")
        if below:
            assert g(ux) < -PREDICTION_SLACK


@given(k=ss_sample, vel=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)), first=st.floats(0.0, 1.0),
       ds=st.lists(st.sampled_from([0.0, 0.5, 1.0]) | st.floats(0.0, 1.0), min_size=1, max_size=4))
def test_the_kept_windows_give_what_a_fresh_model_gives(k, vel, first, ds):
    """The controller's cache of windows (filled by a model over another range of shortenings)
    changes no value: the F^k data equal those of a model formed afresh, bit for bit."""
    mpc, it, prob = _problem(k, vel)
    assume(prob is not None and prob.max_shortening > 0.0)
    dmax = prob.max_shortening
    mpc._shifted_feasibility(it, first * dmax).at(mpc.time + mpc.state.clock_shift)  # fills the cache
    kept = mpc._shifted_feasibility(it, dmax)
    mpc.__dict__.pop("_timing_windows")
    fresh = mpc._shifted_feasibility(it, dmax)
    mpc.__dict__.pop("_timing_windows")
    for f in ds:
        t_plan = mpc.time + (mpc.state.clock_shift + f * dmax)
        assert kept.at(t_plan) == fresh.at(t_plan)
