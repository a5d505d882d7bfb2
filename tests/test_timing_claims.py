"""The step-timing adaptation's claims on the ideal LIP, at the paper's full pushes.

The paper's push (push_recovery: (100, 135, 0) N for 0.1 s at t = 4 s, on the 40.05 kg HRP-4)
and the mixed scenario's two pushes leave every F^k at the planned timing, even with the crossing
regions: the method as published needs its fallback. Choosing the touch-down jointly with the
sub-region recovers them, with every QP optimal, when the swing can fly the crossing route in the
shortened single support: at the default ``swing_max_speed`` (1.5 m/s mean per axis) the route
around the stance sole is too long for the first samples after the push (the search finds no
reachable timing until the fallback has held the DCM for a while); with 2.5 m/s, or with the
direct route a simulator without self-collision allows, it is not. Recovered: every QP optimal
from the push on, and standing at the end (cosim.lip_run).
"""

from __future__ import annotations

import pytest

from cosim.lip_run import run_scenario_lip
from cosim.scenario import load_scenario

TOO_SLOW = pytest.mark.xfail(strict=True, reason=(
    "at swing_max_speed 1.5 m/s the route around the stance sole does not fit the shortened single support "
    "in the first samples after the push: about 20 fallback samples before a feasible timing is found"))

VARIANTS = [
    pytest.param({}, id="defaults", marks=TOO_SLOW),
    pytest.param({"swing_max_speed": 2.5}, id="swing_2.5_m_s"),
]


def _run(name, mode, timing, **params):
    return run_scenario_lip(load_scenario(name), mode, {"timing_adaptation": timing, **params})


def _kinds(r):
    return {o.support_regions[o.used_index].kind for o in r.after_push if o.used_index is not None and o.support_regions}


@pytest.mark.parametrize("settings", VARIANTS + [pytest.param({"crossing_swing": "direct"}, id="direct_route")])
def test_full_push_is_recovered_by_a_crossing_step_with_an_earlier_touch_down(settings):
    r = _run("push_recovery", "nonconvex", True, **settings)
    assert r.recovered, f"{r.infeasible_samples} samples needed a fallback QP"
    assert "K2" in _kinds(r)
    shortened = r.adapted_single_supports
    assert shortened and all(v < r.mpc.params.single_support_duration - 0.05 for v in shortened.values())


@pytest.mark.parametrize("mode, timing", [("nonconvex", False), ("standard", True), ("standard", False)])
def test_full_push_needs_the_fallback_without_the_joint_choice(mode, timing):
    """Neither the crossing regions alone nor the timing alone (standard mode: K1 lies away from the
    push, and a shorter step lowers F^k(K1)'s bound on the push's side) keep the QP feasible."""
    r = _run("push_recovery", mode, timing)
    assert r.infeasible_samples > 0 and not r.recovered


@pytest.mark.parametrize("settings", VARIANTS)
def test_mixed_full_pushes_are_recovered_without_touching_the_obstacle(settings):
    r = _run("mixed", "nonconvex", True, **settings)
    assert r.recovered, f"{r.infeasible_samples} samples needed a fallback QP"
    assert r.adapted_single_supports
    (cx, cy), (sx, sy) = r.obstacles[0]
    p = r.mpc.params
    for x, y in r.mpc.state.landed.T[2:]:  # no landed sole overlaps the obstacle
        assert abs(x - cx) >= (p.foot_length + sx) / 2 or abs(y - cy) >= (p.foot_width + sy) / 2


def test_mixed_full_pushes_need_the_fallback_with_crossing_regions_alone():
    r = _run("mixed", "nonconvex", False)
    assert r.infeasible_samples > 0 and not r.recovered
