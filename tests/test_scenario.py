"""Scenario files: the documented format, and errors that name the offending key."""

from __future__ import annotations

import tomllib

import pytest

from cosim.scenario import ScenarioError, builtin_names, load_scenario, parse_scenario


def _parse(text: str):
    return parse_scenario(tomllib.loads(text), "test")


def test_builtins_are_the_papers_three_experiments():
    assert set(builtin_names()) >= {"push_recovery", "obstacle", "mixed"}
    push = load_scenario("push_recovery")
    assert push.pushes[0].time == pytest.approx(4.0)  # start of the 4th step's single support
    assert push.pushes[0].force == (100.0, 135.0, 0.0) and push.pushes[0].duration == 0.1
    mixed = load_scenario("mixed")
    assert [p.time for p in mixed.pushes] == pytest.approx([6.0, 7.0])
    assert [p.force for p in mixed.pushes] == [(80.0, -105.0, 0.0), (80.0, 120.0, 0.0)]
    ob = load_scenario("obstacle").obstacles[0]
    assert ob.size == (0.04, 0.07, 0.01) and ob.at_footstep == 4


@pytest.mark.parametrize("name", ["push_recovery", "mixed"])
def test_every_builtin_push_goes_from_the_swing_foot_towards_the_support_foot(name):
    """The paper recovers these pushes with crossing steps: each pushes the DCM across the support foot."""
    sc = load_scenario(name)
    p = sc.ismpc_params()
    plan = sc.plan(p, (0.0, 0.1), (0.0, -0.1))
    for pu in sc.pushes:
        side = 1.0 if plan.support_foot_at(pu.time + 1e-6) == "left" else -1.0
        assert plan.phase_at(pu.time + 1e-6) == "single" and pu.force[1] * side > 0.0


def test_gait_relative_push_time():
    sc = _parse("""
duration = 8.0
[walk]
n_steps = 6
[[push]]
at_step = 3
phase = "double"
offset = 0.1
force = [10.0, 0.0, 0.0]
duration = 0.1
""")
    # step 1 starts with the 1 s initial double support, then 0.7 s single support; steps of 1 s
    assert sc.pushes[0].time == pytest.approx(2.7 + 0.1)


def test_explicit_footsteps():
    sc = _parse("""
duration = 4.0
[walk]
footsteps = [[0.2, 0.1, "left"], [0.4, -0.1, "right"]]
""")
    assert sc.footsteps == ((0.2, 0.1, "left"), (0.4, -0.1, "right")) and sc.first_swing == "left"


@pytest.mark.parametrize(
    "text, key",
    [
        ("duration = 5.0\ncolour = 'red'", "colour"),
        ("duration = -1.0", "duration"),
        ("mode = 'standard'", "duration"),
        ("duration = 5.0\nmode = 'fast'", "mode"),
        ("duration = 5.0\n[walk]\nstride_x = 'long'", "walk.stride_x"),
        ("duration = 5.0\n[walk]\nfirst_swing = 'middle'", "walk.first_swing"),
        ("duration = 5.0\n[walk]\nn_steps = 2.5", "walk.n_steps"),
        ("duration = 5.0\n[walk]\nfootsteps = [[0.2, 0.1]]", "walk.footsteps[0]"),
        ("duration = 5.0\n[[push]]\ntime = 1.0\nforce = [1.0, 2.0]\nduration = 0.1", "push[0].force"),
        ("duration = 5.0\n[[push]]\nforce = [1.0, 2.0, 0.0]\nduration = 0.1", "push[0].time"),
        ("duration = 5.0\n[[push]]\nat_step = 40\nforce = [1.0, 2.0, 0.0]\nduration = 0.1", "push[0].at_step"),
        ("duration = 5.0\n[[push]]\ntime = 1.0\nforce = [1.0, 2.0, 0.0]\nduration = 0.1\nwhen = 3", "push[0].when"),
        ("duration = 5.0\n[[obstacle]]\ncenter = [0.8, 0.1]\nsize = [0.04, -0.07, 0.01]", "obstacle[0].size[1]"),
        ("duration = 5.0\n[[obstacle]]\nsize = [0.04, 0.07, 0.01]", "obstacle[0].center"),
        ("duration = 5.0\n[params]\nwarp_drive = 1.0", "params.warp_drive"),
        ("duration = 5.0\n[params]\ncom_height = 'tall'", "params.com_height"),
        ("duration = 5.0\n[params]\ncom_height = -0.7", "com_height"),
        ("duration = 5.0\n[params]\nnonconvex = true", "params.nonconvex"),
        ("duration = 5.0\n[plant]\ncontroller = 'position'", "plant.controller"),
        ("duration = 5.0\n[plant]\ndt = 0.001", "plant.dt"),
        ("duration = 5.0\n[plant]\nqp_every = 0", "plant.qp_every"),
    ],
)
def test_bad_scenarios_name_the_key(text, key):
    with pytest.raises(ScenarioError) as e:
        _parse(text)
    assert key in str(e.value)


def test_plant_table_selects_the_whole_body_controller():
    assert _parse("duration = 5.0\n[plant]\ncontroller = 'torque'").plant == {"controller": "torque"}
    assert _parse("duration = 5.0").plant == {}


def test_unknown_scenario_name_or_unreadable_file(tmp_path):
    with pytest.raises(ScenarioError, match="neither a built-in"):
        load_scenario("no_such_scenario")
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = = 3")
    with pytest.raises(ScenarioError, match="invalid TOML"):
        load_scenario(str(bad))


def _ranged_parameters():
    from cosim.scenario import _NOT_IN_PARAMS, FMU_PARAMETERS

    return [p for p in FMU_PARAMETERS.values() if p.range is not None and p.name not in _NOT_IN_PARAMS]


@pytest.mark.parametrize("port", _ranged_parameters(), ids=lambda p: p.name)
def test_params_are_checked_against_the_fmus_range_at_and_beyond_its_bounds(port):
    """[params] takes an FMU parameter's range from the FMU's ports: a value just outside it is a
    ScenarioError naming the parameter and the range; the bounds themselves pass this check (the
    library may still reject them for other reasons, e.g. a zero step duration)."""
    from cosim.scenario import _param

    r = port.range
    for v in (r.lo, r.hi):
        assert _param(port.name, port.type(v)) == v
    eps = 1 if port.type is int else max(abs(r.lo), abs(r.hi), 1.0) * 1e-9
    for v in (r.lo - eps, r.hi + eps):
        with pytest.raises(ScenarioError, match=rf"params\.{port.name}: .*outside the FMU's accepted range"):
            _param(port.name, port.type(v))


def test_an_out_of_range_param_exits_2_naming_it(tmp_path, capsys):
    from cosim.cli import main

    f = tmp_path / "heavy.toml"
    f.write_text("duration = 1.0\n[params]\ngravity = 1000.0\n")
    assert main(["run", str(f), "--no-plots", "--out", str(tmp_path / "out")]) == 2
    assert "params.gravity: 1000.0 m/s2 is outside the FMU's accepted range [0.1, 100] m/s2" in capsys.readouterr().err
