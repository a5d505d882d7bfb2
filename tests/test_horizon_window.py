"""The horizon model evaluates only the ramps that can move within the horizon (issue 13, item 2):
``MovingBoxCentres.rows``, ``StabilityConstraint.tail_row`` and ``Horizon.at`` give the full
plan-wide computation's values to within 1e-12 at any ``t_k`` (on the sample grid or not), and
a plan's cost per sample no longer grows with its length."""

from __future__ import annotations

import time

import numpy as np
import pytest

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams
from ismpc_core.axis_model import Horizon
from ismpc_core.stability import StabilityConstraint, exp_ramp_integrals
from ismpc_core.zmp_constraint import AnchorRows, MovingBoxCentres


def full_rows(params: ISMPCParams, W: np.ndarray, starts, durations, t_k: float) -> np.ndarray:
    """M(t_k) over every ramp of the plan (the computation before the window)."""
    t = (t_k + params.sampling_time * np.arange(1, params.C + 1))[:, None]
    sigma = np.minimum(np.maximum((t - starts[None, :]) / durations[None, :], 0.0), 1.0)
    return W[0][None, :] + sigma @ (W[1:] - W[:-1])


def full_tail(params: ISMPCParams, W: np.ndarray, starts, durations, t_k: float) -> np.ndarray:
    """The anticipative tail row over every ramp of the plan (the computation before the window)."""
    eta, Tc, Tp = params.eta, params.control_horizon, params.preview_horizon
    s = starts - t_k
    integ = exp_ramp_integrals(s, durations, Tc, Tp, eta)
    hold = np.exp(-eta * Tp) * np.clip((Tp - s) / durations, 0.0, 1.0)
    return W[0] * np.exp(-eta * Tc) + (integ + hold) @ (W[1:] - W[:-1])


def _plans():
    p = ISMPCParams()
    yield p, FootstepPlan.from_walk(p, 0.2, 0.0, 12, "right", (0.0, 0.1), (0.0, -0.1))
    yield p, FootstepPlan.from_walk(p, 0.15, 0.03, 60, "left", (0.1, 0.12), (0.0, -0.08))
    yield p, FootstepPlan.from_walk(p, 0.2, 0.0, 0, "right", (0.0, 0.1), (0.0, -0.1))
    q = ISMPCParams(sampling_time=0.02, control_horizon=0.6, preview_horizon=3.0, step_duration=0.7,
                    double_support_duration=0.2, initial_double_support_duration=0.4)
    rng = np.random.default_rng(3)
    steps = [(0.1 * i + rng.normal(0, 0.02), (0.1 if i % 2 else -0.1) + rng.normal(0, 0.02),
              "left" if i % 2 else "right") for i in range(1, 25)]
    yield q, FootstepPlan.from_footsteps(q, steps, (0.0, 0.1), (0.0, -0.1))


@pytest.mark.parametrize("params, plan", list(_plans()))
def test_windowed_rows_and_tail_equal_the_full_computation_at_any_time(params, plan):
    W = plan.anchor_weights
    s, d = plan.ramp_starts, plan.ramp_durations
    horizon = Horizon(params, plan.anchor_rows, s, d)
    dense = Horizon(params, W, s, d)  # the same from the dense W
    rng = np.random.default_rng(plan.n_steps)
    grid = params.sampling_time * np.arange(-50, int((plan.end_time + 4.0) / params.sampling_time))
    times = np.concatenate([grid, rng.uniform(-1.0, plan.end_time + 4.0, 300), s, s + d, s - params.control_horizon,
                            s + d - params.preview_horizon, s - params.sampling_time])
    worst = 0.0
    for t_k in times:
        M, tail = full_rows(params, W, s, d, t_k), full_tail(params, W, s, d, t_k)
        for h in (horizon, dense):
            timing = h.at(float(t_k))
            assert timing.M.shape == M.shape and timing.t_row.shape == tail.shape
            worst = max(worst, np.max(np.abs(timing.M - M)), np.max(np.abs(timing.t_row - tail)))
            assert np.array_equal(h.centres.rows(float(t_k)), timing.M)
            assert np.array_equal(h.stability.tail_row(float(t_k)), timing.t_row)
    assert worst <= 1e-12


def test_ramps_in_any_order_and_any_anchor_weights_are_evaluated_in_full():
    """Arbitrary inputs of for_plan (not from a plan): no ramp may be skipped."""
    p = ISMPCParams()
    rng = np.random.default_rng(7)
    W = rng.normal(size=(6, 9))
    s = np.array([0.5, 0.1, 2.0, 1.0, 3.0])
    d = np.array([0.3, 0.2, 0.1, 0.6, 0.2])
    centres = MovingBoxCentres.for_plan(p.sampling_time, p.C, W, s, d)
    stab = StabilityConstraint.for_plan(p, W, s, d)
    for t_k in np.linspace(-3.0, 5.0, 81):
        assert np.max(np.abs(centres.rows(t_k) - full_rows(p, W, s, d, t_k))) <= 1e-12
        assert np.max(np.abs(stab.tail_row(t_k) - full_tail(p, W, s, d, t_k))) <= 1e-12


def test_anchor_rows_are_the_dense_anchor_weights():
    p = ISMPCParams()
    for n in (0, 1, 7):
        plan = FootstepPlan.from_walk(p, 0.2, 0.0, n, "left", (0.0, 0.1), (0.0, -0.1))
        assert np.array_equal(np.asarray(plan.anchor_rows), plan.anchor_weights)
        assert np.array_equal(AnchorRows.of(plan.anchor_weights).dense(), plan.anchor_weights)


def _interleaved_medians(lengths: tuple[int, ...], samples: int = 60) -> dict[int, float]:
    """Median ISMPC.step per plan length, the plans stepped in turn (the machine's load hits all)."""
    p = ISMPCParams()
    mpcs = {n: ISMPC(p, FootstepPlan.from_walk(p, 0.2, 0.0, n, "right", (0.0, 0.1), (0.0, -0.1))) for n in lengths}
    times: dict[int, list[float]] = {n: [] for n in lengths}
    for _ in range(samples):
        for n, mpc in mpcs.items():
            t0 = time.perf_counter()
            mpc.step([0.0, 0.0, p.com_height], [0.0, 0.0, 0.0], [0.0, 0.0])
            times[n].append(time.perf_counter() - t0)
    return {n: float(np.median(v)) for n, v in times.items()}


def test_a_sample_of_a_1000_step_plan_costs_about_what_one_of_a_12_step_plan_does():
    ratio = min((lambda m: m[1000] / m[12])(_interleaved_medians((12, 1000))) for _ in range(3))
    print(f"median ISMPC.step, 1000 steps / 12 steps: {ratio:.2f}")
    assert ratio <= 1.5  # it was 35 when every sample multiplied matrices of the whole plan


@pytest.mark.parametrize("params, plan", list(_plans()))
def test_the_timing_columns_hold_every_non_zero_of_M_and_the_tail(params, plan):
    horizon = Horizon(params, plan.anchor_rows, plan.ramp_starts, plan.ramp_durations)
    for t_k in np.linspace(-1.0, plan.end_time + 4.0, 400):
        timing = horizon.at(float(t_k))
        outside = np.ones(plan.n_steps + 2, bool)
        outside[timing.columns] = False
        assert not np.any(timing.M[:, outside]) and not np.any(timing.t_row[outside])
