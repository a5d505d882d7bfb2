"""The rows the QP and F^k are built from: the moving ZMP box (paper eq. (2); ismpc_core/zmp_constraint.py)
and the exponential ramp integrals of the anticipative tail (ismpc_core/stability.py).

Claims:
- sigma_m(t) = clip((t - t_s^m) / T_ds^m, 0, 1): 0 up to the ramp's start, 1 from its end,
  linear in between; sampled at and around both ends;
- mc(t) = M(t) p with every row of M summing to 1 (the centre is an affine combination of the
  footsteps), equal to the plan's anchors interpolated by the ramps; ``MovingBoxCentres.rows``
  is ``centre_rows`` at the horizon's samples t_k + i delta, i = 1..C;
- ``exp_ramp_integrals`` is eta int_a^b exp(-eta tau) sigma(tau) dtau (adaptive quadrature), with
  a and b at and around the ramp's ends.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import quad

from ismpc_core import FootstepPlan, ISMPCParams
from ismpc_core.stability import StabilityConstraint, clip, exp_ramp_integrals, stability_row
from ismpc_core.zmp_constraint import MovingBoxCentres, centre_rows, ramps

P = ISMPCParams()
signed_eps = st.builds(lambda s, m: s * m, st.sampled_from([-1.0, 1.0]), st.sampled_from([1e-9, 1e-4, 0.01, 0.2]))


@given(start=st.floats(-2.0, 5.0), duration=st.floats(0.05, 1.5), at_end=st.booleans(), eps=signed_eps)
def test_ramp_is_zero_before_its_start_one_after_its_end_and_linear_between(start, duration, at_end, eps):
    t = (start + duration if at_end else start) + eps
    sigma = float(ramps(np.array([t]), np.array([start]), np.array([duration]))[0, 0])
    want = min(max((t - start) / duration, 0.0), 1.0)
    assert sigma == pytest.approx(want, abs=1e-12)
    assert 0.0 <= sigma <= 1.0
    if at_end and eps > 0 or not at_end and eps < 0:
        assert sigma == (1.0 if at_end else 0.0)  # clipped: held outside the double support


@given(n=st.integers(2, 8), stride=st.floats(-0.3, 0.3), t_k=st.floats(0.0, 10.0),
       jitter=st.lists(st.floats(-0.05, 0.05), min_size=10, max_size=10))
def test_box_centre_rows_interpolate_the_anchors_and_sum_to_one(n, stride, t_k, jitter):
    """Eq. (2): mc(t) = a_0 + sum_m sigma_m(t) (a_m - a_{m-1}), with the anchors a = W p."""
    plan = FootstepPlan.from_walk(P, stride_x=stride, n_steps=n)
    W, s, d = plan.anchor_weights, plan.ramp_starts, plan.ramp_durations
    p = plan.candidate_vector(0) + np.array(jitter[: W.shape[1]])
    times = t_k + P.sampling_time * np.arange(1, P.C + 1)
    M = centre_rows(W, s, d, times)
    assert np.allclose(M.sum(axis=1), 1.0, atol=1e-12)  # an affine combination of footsteps
    a = W @ p
    for t, row in zip(times[::17], M[::17]):
        sig = [min(max((t - s[m]) / d[m], 0.0), 1.0) for m in range(len(s))]
        want = a[0] + sum(sig[m] * (a[m + 1] - a[m]) for m in range(len(s)))
        assert row @ p == pytest.approx(want, abs=1e-12)
    rows = MovingBoxCentres.for_plan(P.sampling_time, P.C, W, s, d).rows(t_k)
    assert rows.shape == (P.C, W.shape[1])
    assert np.allclose(rows, M, atol=1e-14, rtol=0.0)


@given(start=st.floats(-0.5, 3.0), duration=st.floats(0.05, 1.0), which=st.sampled_from(["a", "b"]),
       end=st.sampled_from(["start", "end"]), eps=signed_eps, width=st.floats(0.1, 2.0))
def test_exp_ramp_integral_matches_quadrature_around_the_ramp_ends(start, duration, which, end, eps, width):
    """eta int_a^b e^{-eta tau} sigma(tau) dtau, with a or b put at a ramp end +- eps."""
    eta = P.eta
    edge = (start if end == "start" else start + duration) + eps
    a, b = (edge, edge + width) if which == "a" else (edge - width, edge)
    a = max(a, 0.0)
    if b <= a:
        return
    got = float(exp_ramp_integrals(np.array([start]), np.array([duration]), a, b, eta)[0])

    def sigma(t: float) -> float:
        return min(max((t - start) / duration, 0.0), 1.0)

    pts = [x for x in (start, start + duration) if a < x < b]
    want = quad(lambda t: eta * np.exp(-eta * t) * sigma(t), a, b, points=pts or None, epsabs=1e-14, epsrel=1e-12)[0]
    assert got == pytest.approx(want, abs=1e-11)


def test_clip_is_min_max():
    x = np.array([-2.0, -0.5, 0.0, 0.5, 2.0])
    assert np.array_equal(clip(x, -1.0, 1.0), np.clip(x, -1.0, 1.0))
    assert np.array_equal(clip(x, np.full(5, 0.1), np.full(5, 0.2)), np.clip(x, 0.1, 0.2))


@pytest.mark.parametrize("tail", ["anticipative", "truncated", "periodic"])
@pytest.mark.parametrize("t_k", [0.0, 2.37, 6.5])
def test_stability_row_is_the_prepared_constraint_at_t_k(tail, t_k):
    """The one-call form and the prepared form (built once per plan) are the same constraint; only
    the anticipative tail has footstep coefficients, and they sum to exp(-eta T_c) (the tail's
    weight: a plan translated by s moves x_u by exp(-eta T_c) s through the tail)."""
    p = P.replace(tail=tail)
    plan = FootstepPlan.from_walk(p, stride_x=0.2, n_steps=6)
    alpha, g, t_row = stability_row(p, plan.anchor_weights, plan.ramp_starts, plan.ramp_durations, t_k)
    sc = StabilityConstraint.for_plan(p, plan.anchor_weights, plan.ramp_starts, plan.ramp_durations)
    assert alpha == sc.alpha and np.array_equal(g, sc.g) and np.array_equal(t_row, sc.tail_row(t_k))
    assert t_row.shape == (plan.anchor_weights.shape[1],)
    if tail == "anticipative":
        assert t_row.sum() == pytest.approx(np.exp(-p.eta * p.control_horizon), abs=1e-12)
    else:
        assert not np.any(t_row)


def test_the_shared_stability_gains_are_read_only():
    """alpha and g do not depend on t_k (module docstring of ismpc_core.stability): one g is built
    per plan and shared by every iteration's axis models, so it must not be writable (an in-place
    change by one model would change the constraint of all the others)."""
    plan = FootstepPlan.from_walk(P, stride_x=0.2, n_steps=4)
    sc = StabilityConstraint.for_plan(P, plan.anchor_weights, plan.ramp_starts, plan.ramp_durations)
    assert not sc.g.flags.writeable
    with pytest.raises(ValueError):
        sc.g[0] = 0.0


def test_shared_constraint_matrix_gives_the_same_qp_as_building_it():
    """The y axis' QP built on the x axis' ``A`` (``AxisQPBuilder.build(shared_A=...)``, a speed-up,
    issue #17) is the QP built from scratch, bit for bit, for the nominal, sole and relaxed layouts,
    with and without the first-footstep row, in double and single support and after the plan."""
    from helpers import mpc_at

    p = ISMPCParams()
    for k in (0, 30, 75, 120, 400, 900):
        mpc = mpc_at(p, k, mode="nonconvex")
        it = mpc.prepare([0.0, 0.0, p.com_height], [0.1, 0.05, 0.0], None)
        mx, my = it.models
        assert mx.Md is my.Md and mx.tD is my.tD and mx.g is my.g  # what ISMPC._solve checks
        for first, relaxed, growth in (((-0.1, 0.3), False, 0.0), ((-0.1, 0.3), False, 0.01),
                                       ((-0.1, 0.3), True, 0.02), (None, False, 0.0), (None, True, 0.0)):
            first = first if my.F else None
            px = mpc._qp.build(mx, float(it.dcm[0]), first, relaxed, growth)
            alone = mpc._qp.build(my, float(it.dcm[1]), first, relaxed, growth)
            shared = mpc._qp.build(my, float(it.dcm[1]), first, relaxed, growth, px.A)
            for name in ("H", "q", "A", "lb", "ub"):
                assert np.array_equal(getattr(alone, name), getattr(shared, name)), (k, first, relaxed, name)


def test_the_qp_template_carries_the_stability_gains_of_the_model_it_is_built_for():
    """The QP template holds the stability row's g (the same array at every t_k of a plan, a
    speed-up, issue #17): A is the model's rows entry by entry, also when one builder serves models
    of two horizons whose g differ (another anchor interpolation, another tail)."""
    from helpers import mpc_at

    p = ISMPCParams()
    mpc = mpc_at(p, 300, mode="nonconvex")
    other = mpc_at(p.replace(tail="truncated"), 300, mode="nonconvex")
    C = p.C
    for m_obj in (mpc, other, mpc):
        it = m_obj.prepare([0.0, 0.0, p.com_height], [0.1, 0.05, 0.0], None)
        for m in it.models:
            for relaxed in (False, True):
                A = mpc._qp.build(m, 0.0, (-0.1, 0.3) if m.F else None, relaxed).A
                F = m.F
                assert np.array_equal(A[0, :C], m.g) and np.array_equal(A[0, C : C + F], m.tD)
                assert np.array_equal(A[1 : 1 + C, :C], mpc._qp.dL)
                assert np.array_equal(A[1 : 1 + C, C : C + F], -m.Md)
                assert A[0, -1] == (1.0 if relaxed else (m.tD[-1] if F else m.g[-1]))
    assert not np.array_equal(mpc.prepare([0.0, 0.0, p.com_height], [0.1, 0.05, 0.0], None).models[0].g,
                              other.prepare([0.0, 0.0, p.com_height], [0.1, 0.05, 0.0], None).models[0].g)


def test_an_axis_model_from_the_callers_fixed_footsteps_is_the_one_built_from_the_plan_vector():
    """AxisModel.build(fixed=...) (the controller zeroes both axes' decision entries in one copy)
    gives the model built from the footstep vector itself, bit for bit, in every field."""
    import dataclasses

    from helpers import mpc_at

    from ismpc_core.axis_model import AxisModel, DecisionColumns

    p = ISMPCParams()
    for k in (0, 75, 300, 900):
        mpc = mpc_at(p, k, mode="nonconvex")
        t_k, n, _, _ = mpc.plan_clock()
        d = mpc._decision(n, t_k) if n < mpc.plan.n_steps else np.zeros(0, dtype=int)
        lo, hi = mpc._kin_boxes(n, len(d))
        timing = mpc._horizon.at(t_k)
        cols = DecisionColumns.of(timing, d)
        fixed = mpc.state.landed.copy()
        fixed[:, d] = 0.0
        for a in (0, 1):
            args = (p, timing, mpc.state.landed[a], mpc._cand[a, d], d, 0.01, lo[a], hi[a], 0.02, 0.05, cols)
            want, got = AxisModel.build(*args), AxisModel.build(*args, fixed[a])
            for f in dataclasses.fields(AxisModel):
                x, y = getattr(want, f.name), getattr(got, f.name)
                assert np.asarray(x).tobytes() == np.asarray(y).tobytes(), (k, a, f.name)


def test_decision_columns_from_a_slice_are_those_from_the_index_array():
    """DecisionColumns.of(span=) (consecutive decision footsteps sliced, a speed-up) gives the
    arrays the index array gives, bit for bit and in the same memory layout (numpy's column
    indexing returns a Fortran-ordered copy; ``Md.T @ w`` rounds differently on a C-ordered one)."""
    from helpers import mpc_at

    from ismpc_core.axis_model import DecisionColumns

    p = ISMPCParams()
    for k in (0, 75, 300, 900):
        mpc = mpc_at(p, k, mode="nonconvex")
        t_k, n, _, _ = mpc.plan_clock()
        d = mpc._decision(n, t_k) if n < mpc.plan.n_steps else np.zeros(0, dtype=int)
        timing = mpc._horizon.at(t_k)
        want = DecisionColumns.of(timing, d)
        got = DecisionColumns.of(timing, d, slice(2 + n, 2 + n + len(d)))
        for name in ("Md", "tD", "gains"):
            x, y = getattr(want, name), getattr(got, name)
            assert x.shape == y.shape and x.strides == y.strides and x.tobytes() == y.tobytes(), (k, name)
            assert not y.flags.writeable
