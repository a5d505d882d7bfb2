"""Tests of the stance sole's integration-drift cancellation (cosim/sole_drift.py, issue #17).

The claims: ``corner_drifts`` is the second-order term of DART's joint-space Euler step at the sole
corners, dt^2 / 2 (Jdot qd)_z (so p(q + dt qd) - p(q) - dt J qd is it up to O(dt^3)); ``drift``
is the mean over the stance sole's corners in the ground, in a single support only; ``shift``
moves the robot vertically by exactly -dz without touching joint angles or velocities.  What it
does to the walk is a DART claim of tests/test_cosim.py (the plain walk's per-step fidelity).
"""

from __future__ import annotations

import numpy as np
import pytest

dart = pytest.importorskip("dartpy")

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from cosim.hrp4_world import HRP4World  # noqa: E402
from cosim.plant_config import PlantConfig  # noqa: E402
from cosim.sole_drift import SoleDriftCorrection, corner_drifts, step_drift  # noqa: E402

# joint velocities of a walking HRP-4 reach ~3 rad/s at the swing hip; the base ~1 m/s, ~1 rad/s
QD_MAX = 3.0


@pytest.fixture(scope="module")
def world():
    return HRP4World(PlantConfig())


def _corner_heights(w: HRP4World, sole, corners: np.ndarray) -> np.ndarray:
    T = sole.getWorldTransform()
    return (corners @ T.rotation().T + T.translation())[:, 2]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), scale=st.sampled_from([0.0, 0.05, 0.5, 1.0]),
       side=st.sampled_from([0, 1]))
def test_corner_drift_is_the_euler_steps_second_order_term(world, seed, scale, side):
    """Displace q by dt qd (what DART's position update does with the new velocities): the corners'
    heights change by dt (J qd)_z + dz up to O(dt^3): halving dt divides the remainder by ~8, while
    dz itself only by 4.  Velocities sampled from 0 (no drift) to QD_MAX on every coordinate."""
    skel = world.skeleton
    q0, qd0 = skel.getPositions().copy(), skel.getVelocities().copy()
    rng = np.random.default_rng(seed)
    try:
        qd = scale * QD_MAX * rng.uniform(-1.0, 1.0, skel.getNumDofs())
        sole = (world.lsole, world.rsole)[side]
        corners = world.sole_corners(sole)
        residuals, drifts = [], []
        for dt in (4e-3, 2e-3):
            skel.setPositions(q0)
            skel.setVelocities(qd)
            z0, dz = corner_drifts(skel, sole, corners, dt)
            T = sole.getWorldTransform()
            r = corners @ T.rotation().T
            J = skel.getWorldJacobian(sole)  # [angular; linear] at the sole origin
            v = J @ qd
            first = dt * (v[5] + np.cross(v[0:3], r)[:, 2])  # dt (J qd)_z at each corner
            skel.setPositions(q0 + dt * qd)
            z1 = _corner_heights(world, sole, corners)
            residuals.append(np.abs(z1 - z0 - first - dz).max())
            drifts.append(np.abs(dz).max())
        if scale == 0.0:
            assert drifts == [0.0, 0.0] and max(residuals) < 1e-15
            return
        assert residuals[0] < 0.35 * drifts[0] + 1e-13  # dz is the bulk of the second-order change
        assert residuals[1] < residuals[0] / 5.0 + 1e-13  # the remainder is O(dt^3)
        assert drifts[1] == pytest.approx(drifts[0] / 4.0, rel=1e-9)  # dz is exactly O(dt^2)
    finally:
        skel.setPositions(q0)
        skel.setVelocities(qd0)


@pytest.mark.parametrize("touching", [(True, False), (False, True), (True, True), (False, False)])
def test_drift_is_the_stance_corners_mean_in_single_support_only_and_shift_moves_the_robot_down(world, touching):
    skel = world.skeleton
    q0, qd0 = skel.getPositions().copy(), skel.getVelocities().copy()
    try:
        qd = 0.5 * np.random.default_rng(3).uniform(-1.0, 1.0, skel.getNumDofs())
        skel.setVelocities(qd)
        dt = 0.005
        soles = (world.lsole, world.rsole)
        corr = SoleDriftCorrection(skel, soles, tuple(world.sole_corners(s) for s in soles), dt)
        dz = corr.drift(touching)
        if touching[0] == touching[1]:
            assert dz == 0.0
            return
        sole = soles[0 if touching[0] else 1]
        z, drift = corner_drifts(skel, sole, world.sole_corners(sole), dt)
        down = z < 0.0  # the initial pose stands on the ground: its lowest corners at z = 0 or just below
        assert dz == (drift[down].mean() if down.any() else drift[np.argmin(z)])
        assert dz != 0.0
        before = [np.asarray(s.getWorldTransform().translation()).copy() for s in soles]
        corr.shift(dz)
        after = [np.asarray(s.getWorldTransform().translation()) for s in soles]
        for b, a in zip(before, after):  # both soles (the whole robot) moved by -dz, vertically only
            assert a[2] - b[2] == pytest.approx(-dz, abs=1e-15)
            assert np.array_equal(a[:2], b[:2])
        assert np.array_equal(skel.getPositions()[6:], q0[6:])  # joint angles untouched
        expected = q0.copy()
        expected[5] -= dz  # the base height moved by exactly -dz: the subtraction on the array, same bits
        assert np.array_equal(skel.getPositions(), expected)
        assert np.array_equal(skel.getVelocities(), qd)  # velocities untouched
    finally:
        skel.setPositions(q0)
        skel.setVelocities(qd0)


def test_rejects_a_bad_time_step(world):
    with pytest.raises(ValueError, match="dt must be > 0"):
        SoleDriftCorrection(world.skeleton, (world.lsole, world.rsole), (np.zeros((4, 3)),) * 2, 0.0)


def test_plant_config_flag_is_checked():
    with pytest.raises(ValueError, match="sole_drift_correction"):
        PlantConfig(sole_drift_correction=1)


# corner heights at and around the ground (z = 0 decides which corners count), with signed zeros and NaN
_Z = st.one_of(st.sampled_from([0.0, -0.0, 5e-324, -5e-324, float("nan")]),
               st.floats(-1e-3, 1e-3, allow_nan=False), st.floats(allow_nan=False, allow_infinity=True))
_DZ = st.one_of(st.floats(-1e-6, 1e-6), st.floats(allow_nan=True, allow_infinity=True), st.just(-0.0))


@settings(max_examples=500, deadline=None)
@given(z=st.lists(_Z, min_size=4, max_size=4), dz=st.lists(_DZ, min_size=4, max_size=4))
def test_step_drift_is_numpys_reduction_bit_for_bit(z, dz):
    """The float reduction is what the arrays gave: drift[z < 0].mean() if any corner is in the ground,
    else drift[argmin(z)], the same float64 bits (a refactor for speed, issue #17)."""
    za, da = np.array(z), np.array(dz)
    down = za < 0.0
    expected = float(da[down].mean()) if down.any() else float(da[int(np.argmin(za))])
    got = step_drift(list(z), list(dz))
    assert np.array([got]).tobytes() == np.array([expected]).tobytes()
