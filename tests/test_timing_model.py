"""The step-timing search's fast paths compute what the straightforward computations do.

- :class:`ismpc_core.timing_model.ShiftedFeasibility` (the exact F^k data at another timing,
  with the timing-independent parts formed once per sample and each ramp's weight in closed form)
  against ``AxisFeasibility.from_dcm_row(Horizon.dcm_row(...))`` and against the QP's own model
  (``AxisModel`` at the shifted plan clock), on sampled single-support states and shortenings at
  and around the duration bounds (the planned timing, the shortest one, a sampling period inside);
- the predicted margins (``timing._margins``, which drops the min/max of ``c1 k`` when ``c1 >= 0``)
  against the general formula, and ``timing.best_margin`` against a dense scan.
"""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from ismpc_core import ISMPCParams
from ismpc_core.feasibility import AxisFeasibility
from ismpc_core.timing import Candidate, Line, Reach, _margins, best_margin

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
