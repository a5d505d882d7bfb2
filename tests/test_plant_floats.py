"""The plant loop's checks on Python floats answer what their numpy formulations answer (issue #17).

``joint_limit_excess`` (``HRP4Plant.joint_limit_violation``) and ``state_is_sane`` (the divergence
check of ``Sensing.finish_period``) take shortcuts (a chained comparison first; sums, max and min
first); these tests compare them with the numpy expressions they replace, on values sampled at and
around the bounds (exactly on a limit, one ulp either side, +-0, +-inf, NaN, sums that overflow).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.plant import joint_limit_excess
from cosim.sensing import MAX_SANE_VELOCITY, state_is_sane

_SPECIAL = (0.0, -0.0, math.inf, -math.inf, math.nan, 1.0e308, -1.0e308)


def _near(x: float) -> st.SearchStrategy[float]:
    """x, one ulp either side of it, or a small step off it."""
    return st.sampled_from([x, math.nextafter(x, math.inf), math.nextafter(x, -math.inf), x + 1e-3, x - 1e-3])


@st.composite
def _joints(draw) -> tuple[list[float], list[float], list[float]]:
    n = draw(st.integers(1, 12))
    lo, q, hi = [], [], []
    for _ in range(n):
        a = draw(st.one_of(st.floats(-3.0, 3.0), st.sampled_from([-math.inf, -1.0])))
        b = draw(st.one_of(st.floats(-3.0, 3.0), st.sampled_from([math.inf, 1.0])))
        a, b = min(a, b), max(a, b)
        kind = draw(st.sampled_from(["inside", "lo", "hi", "far", "special"]))
        if kind == "inside":
            x = draw(st.floats(-3.0, 3.0)) if not (math.isfinite(a) and math.isfinite(b)) else (a + b) / 2
        elif kind == "lo":
            x = draw(_near(a)) if math.isfinite(a) else draw(st.sampled_from([-math.inf, -1e300]))
        elif kind == "hi":
            x = draw(_near(b)) if math.isfinite(b) else draw(st.sampled_from([math.inf, 1e300]))
        elif kind == "far":
            x = draw(st.floats(-10.0, 10.0))
        else:
            x = draw(st.sampled_from(_SPECIAL))
        lo.append(a)
        q.append(x)
        hi.append(b)
    return lo, q, hi


def _excess_numpy(lo: list[float], q: list[float], hi: list[float]) -> tuple[float, int]:
    """The numpy formulation: the per-joint excess, np.argmax's first largest, > 0 or within."""
    with np.errstate(invalid="ignore"):
        excess = np.maximum(np.array(lo) - np.array(q), np.array(q) - np.array(hi))
    i = int(np.argmax(excess))
    return (float(excess[i]), i) if excess[i] > 0.0 else (0.0, -1)


@settings(max_examples=200, deadline=None)
@given(_joints())
def test_joint_limit_excess_is_numpys_maximum_and_argmax(joints):
    lo, q, hi = joints
    got = joint_limit_excess(lo, q, hi)
    want = _excess_numpy(lo, q, hi)
    assert got[1] == want[1]
    assert math.copysign(1.0, got[0]) == math.copysign(1.0, want[0]) and (got[0] == want[0])


def test_joint_limit_excess_on_a_limit_and_one_ulp_past_it():
    assert joint_limit_excess([-1.0], [-1.0], [1.0]) == (0.0, -1)
    past = math.nextafter(1.0, 2.0)
    assert joint_limit_excess([-1.0, -1.0], [0.0, past], [1.0, 1.0]) == (past - 1.0, 1)
    assert joint_limit_excess([-1.0, -1.0], [math.nan, 2.0], [1.0, 1.0]) == (0.0, -1)  # a NaN: "within"


_V = MAX_SANE_VELOCITY


@st.composite
def _states(draw) -> tuple[list[float], list[float]]:
    def value(bound: float) -> float:
        return draw(st.one_of(st.floats(-2 * bound, 2 * bound), _near(bound), _near(-bound),
                              st.sampled_from(_SPECIAL)))

    nq = draw(st.integers(0, 8))
    nv = draw(st.integers(0, 8))
    # positions mostly ordinary, sometimes huge (sums that overflow) or non-finite
    q = [draw(st.one_of(st.floats(-10.0, 10.0), st.sampled_from(_SPECIAL))) for _ in range(nq)]
    v = [draw(st.one_of(st.floats(-10.0, 10.0), st.just(0.0))) if draw(st.booleans()) else value(_V)
         for _ in range(nv)]
    return q, v


def _sane_numpy(q: list[float], v: list[float]) -> bool:
    qa, va = np.array(q, dtype=float), np.array(v, dtype=float)
    return bool(np.isfinite(qa).all()) and (va.size == 0 or bool(np.abs(va).max() < _V))


@settings(max_examples=200, deadline=None)
@given(_states())
def test_state_is_sane_is_numpys_isfinite_and_abs_max(state):
    q, v = state
    assert state_is_sane(q, v) == _sane_numpy(q, v)


def test_state_is_sane_at_the_velocity_bound_and_around_nan():
    assert state_is_sane([0.0], [math.nextafter(_V, 0.0), -math.nextafter(_V, 0.0)])
    assert not state_is_sane([0.0], [0.0, _V])
    assert not state_is_sane([0.0], [0.0, -_V])
    assert not state_is_sane([0.0], [0.0, math.nan, 1.0])  # a NaN max() and min() would skip
    assert not state_is_sane([0.0], [math.inf, -math.inf])  # their sum is NaN
    assert state_is_sane([1.0e308, 1.0e308], [0.0])  # a sum that overflows: element by element, finite
    assert not state_is_sane([1.0, math.nan], [0.0])


def _measurement():
    from cosim.plant_signals import Measurement

    z3 = np.zeros(3)
    return Measurement(0.0, np.array([0.0, 0.0, 0.7]), z3.copy(), np.zeros(2), np.array([0.0, 0.1, 0.0]),
                       np.array([0.0, -0.1, 0.0]), 0.0, 0.0, True, True, z3.copy(), z3.copy())


def _refs():
    from cosim.plant_signals import TaskReferences

    return TaskReferences(com_pos=[0.01, 0.0, 0.7], com_vel=[0.1, 0.0, 0.0], com_acc=[0.2, 0.1, 0.0],
                          lfoot_pos=[0.0, 0.1, 0.0], lfoot_vel=[0.0, 0.0, 0.0], lfoot_yaw=0.0,
                          rfoot_pos=[0.05, -0.1, 0.03], rfoot_vel=[0.3, 0.0, 0.1], rfoot_yaw=0.0, torso_yaw=0.0,
                          com_jerk=[0.5, -0.2, 0.0])


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(["com_pos", "com_vel", "com_acc", "lfoot_pos", "lfoot_vel", "rfoot_pos", "rfoot_vel",
                             "com_jerk"]),
       k=st.integers(0, 2), how=st.sampled_from(["in place", "replaced", "untouched"]),
       value=st.one_of(st.floats(-0.05, 0.05), st.sampled_from([math.nan, math.inf, -math.inf, -0.0])))
def test_check_references_takes_construction_checks_only_for_unchanged_fields(name, k, how, value):
    """The references' construction record stands in for the check only while every field is the
    array construction made, with its values: a field changed in place or replaced is checked again
    (a non-finite value named in the error), and the floats are the fields' values either way."""
    from cosim.plant_config import PlantConfig
    from cosim.plant_signals import TaskReferences, check_references

    r = _refs()
    if how == "in place":
        getattr(r, name)[k] = value
    elif how == "replaced":
        v = getattr(r, name).tolist()
        v[k] = value
        setattr(r, name, v)
    if how != "untouched" and not math.isfinite(value):
        with pytest.raises(ValueError, match=name):
            check_references(r, _measurement(), PlantConfig())
        return
    checked = check_references(r, _measurement(), PlantConfig())
    for n in TaskReferences._VECTORS:
        want = np.asarray(getattr(r, n), dtype=float)
        assert checked.floats[n] == want.tolist()
        assert np.array_equal(checked.vectors[n], want)
    # the floats handed out are new lists: changing them changes neither the references nor the next check
    checked.floats["com_pos"][0] = math.nan
    assert check_references(r, _measurement(), PlantConfig()).floats["com_pos"][0] == float(r.com_pos[0])


def _yaw_sequence() -> list[tuple[float, float, float]]:
    """(left, right, torso) yaws per period: held (0.0), turning, held at a turn, -0.0, back to 0.0."""
    seq = [(0.0, 0.0, 0.0)] * 4
    seq += [(0.01 * i, 0.005 * i, 0.0075 * i) for i in range(1, 6)]
    seq += [seq[-1]] * 3
    seq += [(-0.0, 0.0, -0.0)] * 2 + [(0.0, 0.0, 0.0)] * 2
    return seq


def _torque_run(monkeypatch, cache: bool) -> tuple[list, np.ndarray]:
    import cosim.torque_control as tc
    from cosim.plant import HRP4Plant, PlantConfig
    from cosim.plant_signals import TaskReferences

    if not cache:  # every QP builds its rotations anew (a key equal to no other)
        monkeypatch.setattr(tc, "_PACK_YAWS", lambda *yaws: object())
    plant = HRP4Plant(PlantConfig(controller="torque"))
    seen = []
    compute = plant.controller.whole_body.compute

    def recording(t):
        seen.append(tuple(np.array(r).tobytes() for r in (t.lfoot_rot, t.rfoot_rot, t.torso_rot, t.base_rot)))
        return compute(t)

    plant.controller.whole_body.compute = recording
    hold = TaskReferences.standing(plant.measure())
    for ly, ry, ty in _yaw_sequence():
        d = {k: getattr(hold, k) for k in TaskReferences.__dataclass_fields__}
        d.update(lfoot_yaw=ly, rfoot_yaw=ry, torso_yaw=ty)
        plant.step(TaskReferences(**d))
    monkeypatch.undo()
    return seen, plant.skeleton.getPositions()


def test_torque_rotation_targets_kept_across_qps_are_the_ones_built_anew(monkeypatch):
    """The torque controller keeps a QP's rotation targets while the yaws are bit for bit the same
    (held, -0.0 told from 0.0): every QP gets the matrices it would build, and the run is the same."""
    pytest.importorskip("dartpy")
    kept, q_kept = _torque_run(monkeypatch, cache=True)
    built, q_built = _torque_run(monkeypatch, cache=False)
    assert len(kept) == len(built) == 2 * len(_yaw_sequence())
    assert kept == built
    assert np.array_equal(q_kept, q_built)
    assert len(set(kept)) > 4  # the turn changed them (the test sees a change, not only a constant)
