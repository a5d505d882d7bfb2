"""The plant loop's checks on Python floats answer what their numpy formulations answer (issue #17).

``joint_limit_excess`` (``HRP4Plant.joint_limit_violation``) and ``state_is_sane`` (the divergence
check of ``Sensing.finish_period``) take shortcuts (a chained comparison first; sums, max and min
first); these tests compare them with the numpy expressions they replace, on values sampled at and
around the bounds (exactly on a limit, one ulp either side, +-0, +-inf, NaN, sums that overflow).
"""

from __future__ import annotations

import math

import numpy as np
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
