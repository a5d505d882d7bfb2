"""Each tail form of the stability constraint agrees with numerical integration of the DCM definition

    x_u^k = eta int_{t_k}^inf exp(-eta (tau - t_k)) x_z(tau) dtau    (paper eq. (3)).
"""

import numpy as np
import pytest
from scipy.integrate import quad

from ismpc_core import FootstepPlan, ISMPCParams
from ismpc_core.stability import stability_row
from ismpc_core.zmp_constraint import centre_rows


def _integrate(params, z_of_t, t_end, breaks):
    """eta int_0^t_end exp(-eta t) z(t) dt by adaptive quadrature between breakpoints, plus the
    constant continuation beyond t_end."""
    eta = params.eta
    knots = np.unique(np.clip(np.concatenate([[0.0, t_end], np.asarray(breaks, float)]), 0.0, t_end))
    val = 0.0
    for a, b in zip(knots[:-1], knots[1:]):
        if b - a > 1e-12:
            val += quad(lambda t: eta * np.exp(-eta * t) * z_of_t(t), a, b, epsabs=1e-13, epsrel=1e-12)[0]
    return val + np.exp(-eta * t_end) * z_of_t(t_end - 1e-12)


def _horizon_zmp(params, z0, zdot):
    d, C = params.sampling_time, params.C
    knots = z0 + d * np.concatenate([[0.0], np.cumsum(zdot)])
    return lambda t: np.interp(t, d * np.arange(C + 1), knots), knots[-1]


@pytest.mark.parametrize("t_k", [0.0, 1.23, 3.5, 7.91])
def test_anticipative_tail_matches_integration(t_k):
    p = ISMPCParams()
    plan = FootstepPlan.from_walk(p, stride_x=0.15, n_steps=10)
    rng = np.random.default_rng(int(t_k * 100))
    zdot = rng.normal(0, 0.3, p.C)
    z0 = 0.05
    pvec = plan.candidate_vector(1) + rng.normal(0, 0.02, plan.n_steps + 2)
    alpha, g, trow = stability_row(p, plan.anchor_weights, plan.ramp_starts, plan.ramp_durations, t_k)
    z_h, _ = _horizon_zmp(p, z0, zdot)
    Tc, Tp = p.control_horizon, p.preview_horizon

    def mc(t):
        return (centre_rows(plan.anchor_weights, plan.ramp_starts, plan.ramp_durations, np.array([t_k + t])) @ pvec)[0]

    def z(t):
        if t < Tc:
            return z_h(t)
        return mc(min(t, Tp))

    breaks = list(p.sampling_time * np.arange(p.C + 1)) + list(plan.ramp_starts - t_k) + list(
        plan.ramp_starts + plan.ramp_durations - t_k) + [Tp]
    expected = _integrate(p, z, Tp, sorted(breaks))
    assert alpha * z0 + g @ zdot + trow @ pvec == pytest.approx(expected, abs=1e-8)


def test_truncated_tail_matches_integration():
    p = ISMPCParams(tail="truncated")
    zdot = np.random.default_rng(1).normal(0, 0.3, p.C)
    alpha, g, trow = stability_row(p, np.zeros((2, 2)), np.zeros(1), np.ones(1), 0.0)
    z_h, zC = _horizon_zmp(p, 0.02, zdot)
    expected = _integrate(p, lambda t: z_h(t) if t < p.control_horizon else zC, p.control_horizon,
                          list(p.sampling_time * np.arange(p.C + 1)))
    assert alpha * 0.02 + g @ zdot == pytest.approx(expected, abs=1e-9)
    assert not np.any(trow)


def test_periodic_tail_matches_integration():
    p = ISMPCParams(tail="periodic")
    zdot = np.random.default_rng(2).normal(0, 0.3, p.C)
    alpha, g, _ = stability_row(p, np.zeros((2, 2)), np.zeros(1), np.ones(1), 0.0)
    periods = 12  # exp(-eta * 12 s) ~ 1e-19: the rest is negligible
    d, C = p.sampling_time, p.C
    knots = 0.02 + d * np.concatenate([[0.0], np.cumsum(np.tile(zdot, periods))])
    tt = d * np.arange(C * periods + 1)
    expected = _integrate(p, lambda t: np.interp(t, tt, knots), tt[-1], tt)
    assert alpha * 0.02 + g @ zdot == pytest.approx(expected, abs=1e-7)


def _tail_row_arrays(st, t_k, held):
    """The tail row with the array formula (:func:`exp_ramp_integrals`, numpy clips): what
    ``StabilityConstraint.tail_row`` computed before its Python-float path."""
    from ismpc_core.stability import clip, exp_ramp_integrals

    pr = st.params
    out = np.zeros(st.n_p)
    lo, hi, starts = st._ramps(t_k, held)
    c0, c1, first, steps = st.terms.blocks(lo, hi)
    s, d = starts - t_k, st.ramp_durations[lo:hi]
    integ = exp_ramp_integrals(s, d, pr.control_horizon, pr.preview_horizon, pr.eta)
    hold = st.hold_factor * clip((pr.preview_horizon - s) / d, 0.0, 1.0)
    out[c0:c1] = st.complete_factor * first + (integ + hold) @ steps
    return out


def test_tail_row_float_path_is_bit_identical_to_the_array_formula():
    """The tail row's Python-float path (a speed-up, issue #17) gives the array formula's bits at
    every sample of a walk, between the samples, exactly at the ramps' starts and ends shifted by
    T_c and T_p (where the clips switch), and with the running ramp held back."""
    from ismpc_core.axis_model import Horizon

    p = ISMPCParams()
    plan = FootstepPlan.from_walk(p, stride_x=0.2, n_steps=8, first_swing="left")
    st = Horizon(p, plan.anchor_rows, plan.ramp_starts, plan.ramp_durations).stability
    edges = [e - T for s, d in zip(plan.ramp_starts, plan.ramp_durations) for e in (s, s + d)
             for T in (p.control_horizon, p.preview_horizon)]
    times = [t for t in (list(np.arange(0.0, plan.end_time, p.sampling_time))
                         + list(np.random.default_rng(3).uniform(0.0, plan.end_time, 400))
                         + [e + x for e in edges for x in (-1e-12, 0.0, 1e-12)]) if 0.0 <= t < plan.end_time]
    for t in times:
        n = min(plan.step_index_at(t), plan.n_steps - 1)
        for held in (None, (n, 0.03)):
            assert np.array_equal(st.tail_row(t, held), _tail_row_arrays(st, t, held)), (t, held)
            row, cols = st.tail_row_and_columns(t, held)
            assert cols == st.columns(t, held)
