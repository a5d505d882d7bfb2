"""The ideal LIP plant behind run_cosim (cosim/lip_plant.py): the references of a sample are the
next measurement, a push is a CoM velocity change F delta / m per sample, and through the FMU it
recovers exactly when the library-only LIP run (cosim.lip_run) does."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cosim.lip_plant import GRAVITY, LIPPlant
from cosim.lip_run import HRP4_COM_HEIGHT, HRP4_LEFT_FOOT, HRP4_MASS, HRP4_RIGHT_FOOT
from cosim.plant import TaskReferences

finite = st.floats(-2.0, 2.0, allow_nan=False)


def refs(c, v, a, lf=(0.0, 0.1, 0.0), rf=(0.0, -0.1, 0.0)) -> TaskReferences:
    z = np.zeros(3)
    return TaskReferences(com_pos=c, com_vel=v, com_acc=a, lfoot_pos=lf, lfoot_vel=z, lfoot_yaw=0.0,
                          rfoot_pos=rf, rfoot_vel=z, rfoot_yaw=0.0, torso_yaw=0.0)


def test_initial_state_is_the_hrp4s_feet_and_com_height_at_rest():
    p = LIPPlant()
    m = p.initial_measurement
    assert p.mass == HRP4_MASS
    np.testing.assert_allclose(m.lfoot_pos[:2], HRP4_LEFT_FOOT)
    np.testing.assert_allclose(m.rfoot_pos[:2], HRP4_RIGHT_FOOT)
    assert m.com_pos[2] == HRP4_COM_HEIGHT and not np.any(m.com_vel)
    np.testing.assert_allclose(m.com_pos[:2], 0.5 * (m.lfoot_pos[:2] + m.rfoot_pos[:2]))
    np.testing.assert_allclose(m.zmp, m.com_pos[:2])


@given(c=st.tuples(finite, finite), v=st.tuples(finite, finite), a=st.tuples(finite, finite))
def test_the_references_are_the_next_measurement_and_the_zmp_the_lips(c, v, a):
    p = LIPPlant()
    m = p.step(refs([*c, 0.7], [*v, 0.0], [*a, 0.0], lf=(0.2, 0.1, 0.03)))
    np.testing.assert_array_equal(m.com_pos[:2], c)
    np.testing.assert_array_equal(m.com_vel[:2], v)
    assert m.com_pos[2] == HRP4_COM_HEIGHT  # the LIP's CoM stays on its plane
    # the LIP's dynamics c_ddot = g / z_c (c - z): the ZMP that gives the reference acceleration
    np.testing.assert_allclose(GRAVITY / HRP4_COM_HEIGHT * (m.com_pos[:2] - m.zmp), a, atol=1e-12)
    assert m.lfoot_pos[2] == 0.03 and not m.contact_left and m.contact_right
    assert p.time == pytest.approx(0.01)


@pytest.mark.parametrize("duration", [0.006, 0.01, 0.1, 0.134])
def test_a_push_is_a_velocity_change_f_delta_over_m_per_sample_while_it_lasts(duration):
    p = LIPPlant()
    f = np.array([100.0, -135.0, 50.0])
    p.apply_push(f, duration, body="pelvis")
    n = max(1, round(duration / 0.01))
    zero = [0.0, 0.0, 0.0]
    dv = [p.step(refs([0.0, 0.0, 0.7], zero, zero)).com_vel[:2] for _ in range(n + 2)]
    for k in range(n):
        np.testing.assert_allclose(dv[k], f[:2] * 0.01 / HRP4_MASS, rtol=1e-12)
    for k in range(n, n + 2):
        assert not np.any(dv[k])
    # the impulse, in total: F * n delta (the DART plant's rounding of the duration to its steps)
    np.testing.assert_allclose(np.sum(dv, axis=0) * HRP4_MASS, f[:2] * n * 0.01, rtol=1e-12)


@pytest.mark.parametrize("bad", [dict(force=[1.0, np.nan, 0.0], duration=0.1), dict(force=[1.0, 2.0], duration=0.1),
                                 dict(force=[1.0, 0.0, 0.0], duration=0.0),
                                 dict(force=[1.0, 0.0, 0.0], duration=0.004)])
def test_a_push_it_cannot_apply_is_rejected_with_its_name(bad):
    with pytest.raises(ValueError, match="apply_push"):
        LIPPlant().apply_push(**bad)


def test_it_falls_when_the_com_is_faster_than_the_dart_plants_fall_speed():
    p = LIPPlant()
    zero = [0.0, 0.0, 0.0]
    p.step(refs([0.0, 0.0, 0.7], [2.99, 0.0, 0.0], zero))
    assert not p.fallen and p.events == []
    p.step(refs([0.0, 0.0, 0.7], [2.2, 2.2, 0.0], zero))  # 3.11 m/s
    assert p.fallen and [e.kind for e in p.events] == ["fall"]


@pytest.mark.parametrize("mode,scale", [("standard", 0.9), ("nonconvex", 0.9)])
def test_through_the_fmu_it_recovers_iff_the_library_lip_run_does(mode, scale):
    """The cross-check of the plant: the FMU + master + LIPPlant against cosim.lip_run (the MPC
    alone on its LIP), push_recovery with the paper's push scaled (away from either's boundary:
    the FMU path applies a push during the sample, the library one at its start)."""
    from cosim.lip_run import run_scenario_lip
    from cosim.master import run_cosim
    from cosim.scenario import load_scenario

    sc = load_scenario("push_recovery").with_pushes_scaled(scale)
    lib = run_scenario_lip(sc, mode)
    run = run_cosim(sc, mode=mode, plant_factory=LIPPlant)
    t, status = run.log.array("t"), run.log.array("qp_status")
    fmu_recovered = run.completed and not np.any(status[t >= sc.pushes[0].time - 1e-9] != 0)
    assert fmu_recovered == lib.recovered
    assert run.extra["controller"] == "lip" and len(run.footsteps) == sc.n_steps


def test_an_observer_that_returns_true_ends_the_run_after_that_sample():
    """run_cosim's observers may answer the run's question early (the sweep's LIP runs stop at
    their first fallback sample after the push): the loop ends after the sample whose
    step_finished returned True, and the run is then not completed."""
    from cosim.master import run_cosim
    from cosim.scenario import load_scenario

    class StopAt:
        def __init__(self, n: int) -> None:
            self.n, self.calls = n, 0

        def step_finished(self, t, plant, measurement, outputs) -> bool:
            self.calls += 1
            return self.calls == self.n

    for n in (1, 37):
        stop = StopAt(n)
        run = run_cosim(load_scenario("push_recovery"), plant_factory=LIPPlant, observers=(stop,))
        assert len(run.log) == n == stop.calls and not run.completed and not run.fell
