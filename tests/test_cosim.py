"""The co-simulation end to end: FMU (built from this checkout) + fmpy master + DART HRP-4.

The paper's claims (Sect. V) are checked on the full closed loop for both
modes; the CLI is exercised like a user would.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main as cli_main
from cosim.master import run_cosim
from cosim.scenario import load_scenario
from cosim.summary import summarize
from fmu_src.nonconvex_ismpc_fmu_ports import FallbackQP, Foot, Phase

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def fmu(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fmu")
    r = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--out", str(out), "--no-validate"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return out / "NonConvexISMPC.fmu"


_runs: dict = {}


def _summary(fmu: Path, scenario: str, mode: str, push_scale: float = 1.0, controller: str | None = None,
             timing: bool = False) -> dict:
    key = (scenario, mode, push_scale, controller) + (("timing",) if timing else ())  # _logs' keys: 4 without
    if key not in _runs:
        sc = load_scenario(scenario).with_pushes_scaled(push_scale)
        if controller is not None:
            sc = sc.with_settings(plant={"controller": controller})
        if timing:
            sc = sc.with_settings(params={"timing_adaptation": True})
        run = run_cosim(sc, mode=mode, fmu_path=fmu)
        _runs[key] = summarize(run)
        _logs[key] = {c: run.log.array(c) for c in ("t", "dcm_err_x", "dcm_err_y", "phase", "support_foot",
                                                    "contact_left", "contact_right")}
        _logs[key].update(eta=run.params.eta, mass=run.extra["mass"])
    return _runs[key]


_logs: dict = {}


SHORT = """
name = "short_walk"
duration = 4.5
mode = "nonconvex"
[walk]
stride_x = 0.15
n_steps = 2
first_swing = "right"
[[obstacle]]
center = [1.5, 0.5]
size = [0.04, 0.07, 0.01]
"""


def test_cli_run_writes_summary_log_and_plots(fmu, tmp_path, capsys):
    sc = tmp_path / "short_walk.toml"
    sc.write_text(SHORT)
    out = tmp_path / "out"
    assert cli_main(["run", str(sc), "--out", str(out), "--fmu", str(fmu)]) == 0
    s = json.loads((out / "summary.json").read_text())
    for key in ("scenario", "mode", "completed", "fell", "fall_time", "qp_infeasible_count", "first_infeasible_time",
                "steps_taken", "footsteps", "crossing_steps", "obstacle_contacts", "min_obstacle_clearance",
                "mpc_ms", "real_time_factor", "wall_s"):
        assert key in s
    assert s["completed"] and not s["fell"] and s["steps_taken"] == 2 and s["qp_infeasible_count"] == 0
    assert s["min_obstacle_clearance"] > 0.5
    assert {"t", "x", "y", "foot", "region_kind"} <= set(s["footsteps"][0])
    header = (out / "log.csv").read_text().splitlines()[0].split(",")
    assert {"t", "com_x", "zmp_x", "dcm_x", "com_ref_x", "zmp_ref_x", "feas_xu_min", "selected_region"} <= set(header)
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert "com_zmp.png" in pngs and any(p.startswith("top_view_") for p in pngs)
    assert (out / "top_view.gif").stat().st_size > 10_000


def test_cli_controller_option_runs_the_torque_plant(fmu, tmp_path):
    sc = tmp_path / "short_walk.toml"
    sc.write_text(SHORT.replace("duration = 4.5", "duration = 2.0"))
    out = tmp_path / "out"
    assert cli_main(["run", str(sc), "--out", str(out), "--fmu", str(fmu), "--no-plots", "--controller", "torque"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["controller"] == "torque" and s["completed"] and s["qp_infeasible_count"] == 0



def test_cli_push_scale_scales_every_push(fmu, tmp_path):
    sc = tmp_path / "short_push.toml"
    sc.write_text(SHORT.replace("duration = 4.5", "duration = 1.6")
                  + "[[push]]\ntime = 1.5\nforce = [10.0, -20.0, 0.0]\nduration = 0.05\n")
    out = tmp_path / "out"
    assert cli_main(["run", str(sc), "--out", str(out), "--fmu", str(fmu), "--no-plots", "--push-scale", "0.5"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["pushes"] == [{"time": 1.5, "force": [5.0, -10.0, 0.0], "duration": 0.05, "body": "torso"}]


def test_cli_compare_runs_the_variants_side_by_side(fmu, tmp_path, capsys):
    sc = tmp_path / "short_walk.toml"
    sc.write_text(SHORT.replace("duration = 4.5", "duration = 2.0"))
    out = tmp_path / "cmp"
    assert cli_main(["compare", str(sc), "--out", str(out), "--fmu", str(fmu),
                     "--variants", "nonconvex+timing,standard"]) == 0
    summaries = json.loads((out / "compare.json").read_text())
    assert [x["variant"] for x in summaries] == ["standard", "nonconvex+timing"]  # in the canonical order
    assert all(x["completed"] for x in summaries)
    assert (out / "com_zmp_compare.png").stat().st_size > 10_000
    assert (out / "standard" / "summary.json").is_file() and (out / "nonconvex_timing" / "log.csv").is_file()
    table = (out / "compare.txt").read_text()
    assert table.splitlines()[0].split() == ["variant", "standard", "nonconvex+timing"]  # a column per variant
    assert "nonconvex+timing" in capsys.readouterr().out


def test_cli_variants_and_timing_flags(fmu, tmp_path, capsys):
    from cosim.cli import VARIANTS, parse_variants

    assert parse_variants(None, False) == [("standard", False), ("standard", True), ("nonconvex", False),
                                           ("nonconvex", True)]
    assert [v for v in VARIANTS] == ["standard", "standard+timing", "nonconvex", "nonconvex+timing"]
    assert parse_variants(None, True) == [("standard", True), ("nonconvex", True)]
    assert cli_main(["compare", "push_recovery", "--variants", "nonconvex,fast", "--fmu", str(fmu)]) == 2
    assert "--variants" in capsys.readouterr().err
    sc = tmp_path / "short_walk.toml"
    sc.write_text(SHORT.replace("duration = 4.5", "duration = 1.0"))
    out = tmp_path / "timed"
    assert cli_main(["run", str(sc), "--timing", "--out", str(out), "--fmu", str(fmu), "--no-plots"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["variant"] == "nonconvex+timing" and summary["timing_adaptations"]["count"] == 0


def test_plant_table_reaches_the_plant_config():
    from cosim.master import plant_config_of

    c = plant_config_of({"controller": "velocity", "qp_every": 2})
    assert c.controller == "velocity" and c.id_gains.qp_every == 2
    assert plant_config_of({}).controller == "torque" and plant_config_of({}).id_gains.qp_every == 1


def test_cli_list_and_errors(fmu, tmp_path, capsys):
    assert cli_main(["list"]) == 0
    assert "push_recovery" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = 3.0\n[walk]\nstrides = 3\n")
    assert cli_main(["run", str(bad), "--fmu", str(fmu)]) == 2
    assert "walk.strides" in capsys.readouterr().err
    assert cli_main(["run", "push_recovery", "--fmu", str(tmp_path / "missing.fmu")]) == 3
    assert cli_main(["run", "push_recovery", "--push-scale", "-1", "--fmu", str(fmu)]) == 2
    assert "--push-scale" in capsys.readouterr().err


def test_references_beyond_the_plant_limits_stop_the_run_naming_the_limit(fmu):
    from cosim.master import CosimError
    from cosim.plant import PlantConfig

    with pytest.raises(CosimError, match=r"max_reference_velocity.*\[params\]"):  # the first swing is faster
        run_cosim(load_scenario("push_recovery"), fmu_path=fmu, plant_config=PlantConfig(max_reference_velocity=0.3))


# -- the paper's claims on the full co-simulation -------------------------------------------
def test_push_recovery_standard_hits_infeasibility_or_falls(fmu):
    s = _summary(fmu, "push_recovery", "standard")
    assert s["qp_infeasible_count"] > 0 or s["fell"]


def test_obstacle_standard_steps_on_it(fmu):
    s = _summary(fmu, "obstacle", "standard")
    assert s["obstacle_contacts"] > 0 and s["min_obstacle_clearance"] < 0


def test_obstacle_nonconvex_never_touches_it(fmu):
    s = _summary(fmu, "obstacle", "nonconvex")
    assert s["completed"] and not s["fell"] and s["qp_infeasible_count"] == 0
    assert s["obstacle_contacts"] == 0 and s["min_obstacle_clearance"] > 0
    kinds = [f["region_kind"] for f in s["footsteps"]]
    assert "K1b" in kinds and "K1f" in kinds  # lands behind it, then steps over it (paper Sect. V-B)


# Not reproduced at the paper's full push (see the README's "Results"): on the ideal LIP the push at
# t = 4 s puts the DCM about 1 cm outside F^k(K2) as well as F^k(K1) (the non-convex scheme keeps a
# feasible QP up to 0.9x of it; the sole fallback then still recovers it with a crossing step), and
# the DART HRP-4 falls from 0.85x (torque plant) in both modes; the mixed scenario's two pushes make
# it take two crossing steps and fall. The mechanisms are reproduced at 0.78x (push_recovery) and
# 0.65x (mixed) (tests below). strict=True:
# these fail the suite as soon as they start passing, so the README must then be updated.
NOT_REPRODUCED = "paper claim not reproduced by the DART co-simulation (README: Results)"


@pytest.mark.xfail(strict=True, reason=NOT_REPRODUCED)
def test_push_recovery_nonconvex_recovers_with_a_crossing_step(fmu):
    s = _summary(fmu, "push_recovery", "nonconvex")
    assert s["completed"] and not s["fell"]
    assert any(f["region_kind"] in ("K2", "K3") for f in s["footsteps"] if f["t"] > 4.0)


@pytest.mark.xfail(strict=True, reason=NOT_REPRODUCED)
def test_mixed_nonconvex_recovers_and_avoids_the_obstacle(fmu):
    s = _summary(fmu, "mixed", "nonconvex")
    assert s["completed"] and not s["fell"] and s["obstacle_contacts"] == 0


# Issue #12's DART goal: the joint choice (step timing with the sub-region) recovers the full pushes
# on the ideal LIP (tests/test_timing_claims.py), not on the DART HRP-4. The crossing swing the LIP
# needs for every QP optimal (about 40 m/s^2 under the DART master's tangent route) asks for about
# three times the CoP shift the stance sole allows (0.89 cm per m/s^2 of swing acceleration, measured:
# tools/swing_budget.py; README: Results). Under DART's 16 m/s^2 limit the search finds no timing for
# the first samples after the push, and both runs fall.
DART_TIMING_NOT_REPRODUCED = "issue #12's DART goal: the full push's crossing swing exceeds the HRP-4's sole (README)"


@pytest.mark.xfail(strict=True, reason=DART_TIMING_NOT_REPRODUCED)
def test_push_recovery_nonconvex_timing_recovers_the_full_push_with_a_crossing_step(fmu):
    s = _summary(fmu, "push_recovery", "nonconvex", timing=True)
    assert s["completed"] and not s["fell"] and s["joint_limit_violation"]["max_rad"] < 0.02
    assert any(f["region_kind"] in ("K2", "K3") for f in s["footsteps"] if f["t"] > 4.0)


@pytest.mark.xfail(strict=True, reason=DART_TIMING_NOT_REPRODUCED)
def test_mixed_nonconvex_timing_recovers_the_full_pushes_without_touching_the_obstacle(fmu):
    s = _summary(fmu, "mixed", "nonconvex", timing=True)
    assert s["completed"] and not s["fell"] and s["obstacle_contacts"] == 0
    assert s["joint_limit_violation"]["max_rad"] < 0.02


# The mechanism of Sect. V-A, reproduced in DART at a reduced push: with the torque-level plant, the
# paper's push scaled by 0.75-0.80 (README: Results, scan) exits F^k(K1) but not F^k(K2): the
# non-convex scheme keeps its QP feasible and recovers with a crossing step; the standard one goes
# infeasible and falls. 0.78: the middle of that band.
MECHANISM_SCALE = 0.78


def test_reduced_push_torque_plant_nonconvex_recovers_with_a_crossing_step(fmu):
    s = _summary(fmu, "push_recovery", "nonconvex", MECHANISM_SCALE, "torque")
    assert s["completed"] and not s["fell"] and s["qp_infeasible_count"] == 0
    assert s["joint_limit_violation"]["max_rad"] < 0.02  # the crossing step within the URDF's joint limits
    assert any(f["region_kind"] in ("K2", "K3") and f["qp"] == FallbackQP.none.name for f in s["footsteps"] if f["t"] > 4.0)


def test_reduced_push_torque_plant_standard_hits_infeasibility_or_falls(fmu):
    s = _summary(fmu, "push_recovery", "standard", MECHANISM_SCALE, "torque")
    assert s["qp_infeasible_count"] > 0 or s["fell"]
    assert s["crossing_steps"] == 0


# Issue #17 (plant fidelity): the ideal LIP recovers the paper's push with the crossing regions up to
# about 0.9x of it. The goal: the DART HRP-4 does too at 0.87x, every QP optimal, a crossing step,
# while the standard scheme needs the fallback QPs. With the default route, which keeps the soles
# apart, it fell (5.69 s): the tangent route's quintics to rest at the stance sole's corner peaked at
# 24 / 38 m/s^2, and the swing leg's acceleration pinned the stance CoP at the sole's edges. With the
# swing time-scaled under cosim.master.DART_SWING_MAX_ACCEL (16 m/s^2; the corner passed at speed,
# the reach box following the limit) it recovers (measured: every QP optimal, per-single-support
# dcm_err max 27 mm; 38 mm with the touch-down press, PlantConfig.touchdown_press, which kept 0.89x
# on 9 fallback samples where the limit alone fell). With the stance sole's integration drift
# cancelled (PlantConfig.sole_drift_correction) and the CoM task weighted 5x more (IDGains.w_com
# 5000): max 7.3 mm at 0.87x, and every QP optimal up to 0.89x (7.4 mm; 0.9x: 2 fallback samples,
# where the ideal LIP with DART's swing needs 6).
FIDELITY_SCALE = 0.87


def test_push_of_087_torque_plant_nonconvex_recovers_with_every_qp_optimal(fmu):
    s = _summary(fmu, "push_recovery", "nonconvex", FIDELITY_SCALE, "torque")
    assert s["completed"] and not s["fell"] and s["qp_infeasible_count"] == 0
    assert s["joint_limit_violation"]["max_rad"] < 0.02
    assert any(f["region_kind"] in ("K2", "K3") and f["qp"] == FallbackQP.none.name for f in s["footsteps"] if f["t"] > 4.0)


def test_push_of_089_torque_plant_nonconvex_recovers_with_every_qp_optimal(fmu):
    """Issue #17's band: "for nonconvex at least up to 0.89x" (the ideal LIP with DART's swing needs 2
    fallback samples there; DART none)."""
    s = _summary(fmu, "push_recovery", "nonconvex", 0.89, "torque")
    assert s["completed"] and not s["fell"] and s["qp_infeasible_count"] == 0
    assert s["joint_limit_violation"]["max_rad"] < 0.02
    assert any(f["region_kind"] in ("K2", "K3") and f["qp"] == FallbackQP.none.name for f in s["footsteps"] if f["t"] > 4.0)


def test_push_of_087_torque_plant_standard_falls_or_needs_the_fallback(fmu):
    s = _summary(fmu, "push_recovery", "standard", FIDELITY_SCALE, "torque")
    assert s["fell"] or s["qp_infeasible_count"] > 0
    assert s["crossing_steps"] == 0


def test_plant_fidelity_leaves_the_push_out_and_counts_each_single_support(fmu):
    """summary.json's plant_fidelity: one entry per single support up to the end of the run; the
    crossing step's sum is that of |dcm_err| over its samples outside the push (recomputed here
    from the log), while the push's own samples carry its DCM jump (impulse / (m eta), about 9 cm
    at 0.78x), which would otherwise swamp the plant's share; the run's maximum is the largest sum."""
    s = _summary(fmu, "push_recovery", "nonconvex", MECHANISM_SCALE, "torque")
    log = _logs[("push_recovery", "nonconvex", MECHANISM_SCALE, "torque")]
    fid = s["plant_fidelity"]
    steps = [f["step"] for f in fid["per_single_support"]]
    assert steps == sorted(set(steps)) and len(steps) == s["steps_taken"]
    push = s["pushes"][0]
    jump = float(np.hypot(*push["force"][:2])) * push["duration"] / log["mass"] / log["eta"]
    crossing = next(f for f in fid["per_single_support"] if f["t_start"] <= push["time"] < f["t_end"])
    assert crossing["samples"] == round((crossing["t_end"] - crossing["t_start"] - push["duration"]) / 0.01)
    t, err = log["t"], np.hypot(log["dcm_err_x"], log["dcm_err_y"])
    in_step = (t > crossing["t_start"] - 1e-9) & (t < crossing["t_end"] - 1e-9)
    pushed = (t > push["time"] - 1e-9) & (t < push["time"] + push["duration"] - 1e-9)
    assert crossing["sum_abs_dcm_err_m"] == pytest.approx(float(err[in_step & ~pushed].sum()), rel=1e-12)
    assert err[in_step & pushed].sum() > 0.5 * jump  # what leaving the push out leaves out
    assert fid["max_m"] == max(f["sum_abs_dcm_err_m"] for f in fid["per_single_support"])


# The mixed scenario's claim (Sect. V-C) at reduced pushes: with both pushes scaled by 0.60-0.70 (a
# scan, README: Results) the non-convex scheme completes without an obstacle contact or an
# infeasible QP, while the standard one steps on the obstacle (and ends as on the ideal LIP). 0.65: the
# middle of that band (at 0.70 it also takes a K2 crossing step; from 0.72 it falls).
MIXED_MECHANISM_SCALE = 0.65


def test_reduced_pushes_mixed_nonconvex_completes_without_touching_the_obstacle(fmu):
    s = _summary(fmu, "mixed", "nonconvex", MIXED_MECHANISM_SCALE, "torque")
    assert s["completed"] and not s["fell"] and s["qp_infeasible_count"] == 0
    assert s["joint_limit_violation"]["max_rad"] < 0.02
    assert s["obstacle_contacts"] == 0
    assert "K1b" in [f["region_kind"] for f in s["footsteps"]]


def test_reduced_pushes_mixed_standard_steps_on_the_obstacle_and_ends_as_on_the_lip(fmu):
    """The standard scheme ignores the obstacle: it steps on it (the paper's point). At these reduced
    pushes the ideal LIP with DART's swing settings (cosim.lip_run) recovers with the standard scheme
    too, and DART ends the same way, with or without fallback QPs as the LIP: the plant does what
    the LIP promises here (issue #17). Before the touch-down press and the swing limit DART needed
    300 fallback samples, before the whole sole and the CoM jerk feed-forward it fell."""
    from cosim.lip_run import run_scenario_lip
    from cosim.master import DART_CROSSING_SWING, DART_SWING_MAX_ACCEL

    s = _summary(fmu, "mixed", "standard", MIXED_MECHANISM_SCALE, "torque")
    lip = run_scenario_lip(load_scenario("mixed").with_pushes_scaled(MIXED_MECHANISM_SCALE), "standard",
                           {"crossing_swing": DART_CROSSING_SWING, "swing_max_accel": DART_SWING_MAX_ACCEL})
    assert s["obstacle_contacts"] > 0
    assert s["completed"] == lip.standing
    assert (s["qp_infeasible_count"] > 0) == (lip.infeasible_samples > 0)


def test_mixed_nonconvex_avoids_the_obstacle_before_the_pushes(fmu):
    """Lands behind the obstacle and never on it (the swing foot that then steps over it, right
    after the first push, passes less than 1 cm above its top: no contact, but no positive
    horizontal clearance either, so that is not asserted)."""
    from cosim.summary import _rect_distance

    s = _summary(fmu, "mixed", "nonconvex")
    assert s["obstacle_contacts"] == 0
    assert s["fall_time"] is None or s["fall_time"] > 6.0  # the obstacle is passed; the pushes start at 6 s
    assert "K1b" in [f["region_kind"] for f in s["footsteps"]]
    ob = s["obstacles"][0]
    p = load_scenario("mixed").ismpc_params()
    for f in s["footsteps"]:
        assert _rect_distance((f["measured_x"], f["measured_y"]), (p.foot_length, p.foot_width),
                              ob["center"], ob["size"][:2]) > 0.0


def test_plots_rebuild_exactly_what_the_fmu_selected(fmu):
    """The top views recompute the decomposition and every F^k with the library: at each sample they
    must agree with the FMU's own selection and F^k bounds (obstacle run: K1b, K1f, K2, K3 occur)."""
    import numpy as np

    from ismpc_core import KIND_CODES
    from cosim.summary import mpc_view

    run = run_cosim(load_scenario("obstacle"), mode="nonconvex", fmu_path=fmu)
    c = run.log.columns
    for k in range(0, len(run.log), 5):
        it = mpc_view(run, k)
        sel = it.selection
        kind = it.regions[sel.index].kind if sel is not None and sel.feasible else "none"
        assert KIND_CODES.get(kind, KIND_CODES["piece"]) == int(c["selected_region_kind"][k]), k
        if sel is not None:
            fmu_bounds = [c[n][k] for n in ("feas_xu_min", "feas_xu_max", "feas_yu_min", "feas_yu_max")]
            assert np.allclose(it.fk(sel.index).bounds, fmu_bounds, atol=1e-9), k


def test_a_plant_that_diverges_ends_the_run_as_a_fall(fmu, monkeypatch):
    """The plant records a fall and raises when DART diverges; the run must report that fall."""
    from cosim import plant as plant_mod

    real_step = plant_mod.HRP4Plant.step

    def diverging_step(self, refs):
        if self.time >= 1.5:
            self.sensing.record_fall(self.time, (0.0, 0.0, 0.0), "simulation diverged")
            raise RuntimeError("DART simulation diverged (test)")
        return real_step(self, refs)

    monkeypatch.setattr(plant_mod.HRP4Plant, "step", diverging_step)
    s = summarize(run_cosim(load_scenario("push_recovery"), fmu_path=fmu))
    assert s["fell"] and not s["completed"] and abs(s["fall_time"] - 1.5) < 0.011


def test_scenario_params_are_exactly_the_fmus_parameters(fmu):
    """A scenario's [params] accepts every FMU parameter, with its type, and nothing else."""
    from fmpy import read_model_description

    from cosim.scenario import FMU_PARAMETERS

    fmi_type = {float: "Real", int: "Integer", bool: "Boolean", str: "String"}
    md = read_model_description(str(fmu))
    declared = {v.name: v.type for v in md.modelVariables if v.causality == "parameter"}
    assert {k: fmi_type[port.type] for k, port in FMU_PARAMETERS.items()} == declared


def test_the_plant_departs_from_the_lip_by_the_push_and_little_else(fmu):
    """log.csv's DCM prediction error (the plant's DCM against the generator's one-sample LIP
    prediction): in the walk before the push it stays below 1 mm per sample and 2 mm in total (it
does not drift); over the push's samples
    it adds up to the push's DCM jump, impulse / (m eta) (the LIP's dv = F dt / m, seen in the DCM
    as dv / eta)."""
    s = _summary(fmu, "push_recovery", "nonconvex", MECHANISM_SCALE, "torque")
    log = _logs[("push_recovery", "nonconvex", MECHANISM_SCALE, "torque")]
    push = s["pushes"][0]
    t = log["t"]
    before = t < push["time"] - 1e-9
    during = (t > push["time"] - 1e-9) & (t < push["time"] + push["duration"] - 1e-9)
    for i, a in enumerate("xy"):
        err = log[f"dcm_err_{a}"]
        assert abs(err[before].sum()) < 2e-3 and np.abs(err[before]).max() < 1e-3
        jump = push["force"][i] * push["duration"] / log["mass"] / log["eta"]
        assert 0.9 * jump < err[during].sum() < 1.05 * jump, (a, err[during].sum(), jump)


def test_observers_and_the_plant_factory_see_every_sample_as_the_log_does(fmu):
    """run_cosim's contract: ``plant_factory(config, obstacles)`` builds the plant from the resolved
    obstacles; every observer's ``step_finished(t, plant, measurement, outputs)`` runs once per
    sample after the plant stepped, with the end time, the plant's measurement after the step
    and the FMU's outputs by name (all of the model description's); ``finished(run)`` at the end."""
    import tomllib

    from cosim.plant import HRP4Plant
    from cosim.scenario import parse_scenario
    from fmu_src.nonconvex_ismpc_fmu_ports import OUTPUTS

    built = []

    def factory(config, obstacles):
        built.append(tuple(obstacles))
        return HRP4Plant(config, obstacles)

    class Probe:
        def __init__(self):
            self.calls, self.run = [], None

        def step_finished(self, t, plant, measurement, outputs):
            assert measurement.time == plant.measure().time
            self.calls.append((t, measurement.com_pos[0], dict(outputs)))

        def finished(self, run):
            self.run = run

    probe = Probe()
    sc = parse_scenario(tomllib.loads(SHORT.replace("duration = 4.5", "duration = 0.3")), "short")
    run = run_cosim(sc, fmu_path=fmu, plant_factory=factory, observers=[probe])
    assert built[-1] == (((1.5, 0.5), (0.04, 0.07, 0.01)),) and probe.run is run
    h = run.params.sampling_time
    assert [t for t, _, _ in probe.calls] == pytest.approx([(k + 1) * h for k in range(len(run.log))])
    com_x = run.log.array("com_x")  # the log row of sample k holds the measurement at its start
    assert [x for _, x, _ in probe.calls][:-1] == com_x[1:].tolist()
    names = [p.name for p in OUTPUTS]
    assert all(list(o) == list(probe.calls[0][2]) and set(o) == set(names) for _, _, o in probe.calls)
    assert [o["com_ref_x"] for _, _, o in probe.calls] == run.log.columns["com_ref_x"]


PLAIN_WALK_FIDELITY = 2e-3  # m of |dcm_err| summed over a single support (issue #17)


def _plain_walk(fmu):
    return _summary(fmu, "push_recovery", "nonconvex", 0.0, "torque")["plant_fidelity"]


def test_plain_walk_drifts_from_the_lip_by_less_than_2_mm_per_step_on_average(fmu):
    fid = _plain_walk(fmu)
    assert len(fid["per_single_support"]) == 10
    assert fid["total_m"] / len(fid["per_single_support"]) < PLAIN_WALK_FIDELITY


# Issue #17: every single support of the plain walk below 2 mm. Measured: 0.71-1.08 mm per single
# support. Before the stance sole's integration drift was cancelled (PlantConfig.sole_drift_correction,
# cosim/sole_drift.py) 0.75-2.51 mm: DART's joint-space Euler step lifted the loaded stance sole by up
# to 0.45 mm/s late in each single support until its contact was lost for a DART step, and the QP's
# stance torques then slammed the foot 0.2-1.9 mm into the ground (0.4-0.8 mm of DCM error in that
# sample); whether it happened depended on the depth at touch-down.
def test_plain_walk_drifts_from_the_lip_by_less_than_2_mm_in_every_step(fmu):
    assert _plain_walk(fmu)["max_m"] < PLAIN_WALK_FIDELITY


def test_plain_walk_swing_foot_takes_the_load_at_the_planned_touch_down(fmu):
    """Issue #17, touch-down handling: when the generator's double support starts, the landing foot
    is on the ground within two control periods (DART reports a contact on its sole), so the ZMP
    can move onto it as the MPC plans. Without PlantConfig.touchdown_press the swing foot's PD left
    it hovering a fraction of a mm above the ground, unloaded, for 0.12-0.13 s of the 0.3 s double
    support."""
    _summary(fmu, "push_recovery", "nonconvex", 0.0, "torque")
    log = _logs[("push_recovery", "nonconvex", 0.0, "torque")]
    t, phase, support = log["t"], log["phase"], log["support_foot"]
    dt = float(t[1] - t[0])
    touch_downs = [i for i in range(1, len(t)) if phase[i - 1] == Phase.single and phase[i] == Phase.double]
    assert len(touch_downs) >= 9
    for i in touch_downs:
        landing = "contact_right" if support[i - 1] == Foot.left else "contact_left"
        first = next(j for j in range(i - 1, len(t)) if log[landing][j])
        assert (first - i) * dt <= 2 * dt + 1e-9, f"touch-down planned at {t[i]:.2f} s, contact at {t[first]:.2f} s"


def test_the_recorder_appends_each_value_to_its_column_and_starts_a_column_where_its_name_appears():
    """Recorder.add (log.csv's column store): each value of a row goes, as a float, to the column
    of its name; a name first seen in a later row starts its column there (columns in first-seen
    order), and a name a row lacks leaves its column as it is."""
    from cosim.observers import Recorder

    rows = [{"t": 0.0, "a": 1, "b": np.float64(2.5)}, {"t": 0.01, "a": 2, "b": 3.0},
            {"t": 0.02, "b": 3.5, "a": True, "c": -1.0}, {"c": np.int64(7), "t": 0.03}, {"c": 8.0, "t": 0.04},
            {"t": 0.05, "a": 4, "b": 5.0}]
    rec = Recorder()
    spec: dict[str, list[float]] = {}
    for i, row in enumerate(rows):
        rec.add(row)
        for name, v in row.items():
            spec.setdefault(name, []).append(float(v))
        if i in (1, 4):  # read while rows keep coming: complete so far, and later rows still land
            assert rec.columns == spec and len(rec) == len(spec["t"])
    assert list(rec.columns) == list(spec) == ["t", "a", "b", "c"] and rec.columns == spec
    assert all(type(v) is float for col in rec.columns.values() for v in col) and len(rec) == len(rows)


def test_the_recorder_steps_build_the_rows_add_builds():
    """Recorder.step_finished's rows as tuples (outputs named as the sample before) are the rows
    ``add`` builds from the merged dictionary, also when the outputs' names change, clash with a
    measured column, or another row is added in between."""
    from cosim.observers import Recorder, dcm_prediction_error, measured_row
    from cosim.plant_signals import Measurement

    rng = np.random.default_rng(5)

    def meas() -> Measurement:
        v = rng.standard_normal(20).tolist()
        return Measurement(0.0, np.array(v[0:3]), np.array(v[3:6]), np.array(v[6:8]), np.array(v[8:11]),
                           np.array(v[11:14]), v[14], v[15], v[16] > 0, v[17] > 0, np.array(v[17:20]),
                           np.zeros(3))

    def outputs(extra: dict) -> dict:
        names = ["com_ref_x", "com_ref_y", "com_ref_vx", "com_ref_vy", "phase", "zmp_ref_x"]
        out = {n: float(x) for n, x in zip(names, rng.standard_normal(len(names)))}
        out["phase"] = int(rng.integers(0, 2))  # an integer output (as the FMU's enumerations)
        out.update(extra)
        return out

    h, eta = 0.01, 3.7
    m0 = meas()
    rec, spec = Recorder(m0, h, eta), Recorder()
    prev = m0
    schedule = [{}] * 3 + [{"flag": True}] * 2 + [{"com_x": 1.5}] * 2 + [{}] * 2 + ["add"] + [{}] * 2
    for k, extra in enumerate(schedule):
        if extra == "add":  # a row of other names in between
            rec.add({"t": -1.0, "other": 2.0})
            spec.add({"t": -1.0, "other": 2.0})
            continue
        m, out = meas(), outputs(extra)
        rec.step_finished(0.0, None, m, out)
        spec.add({"t": len([e for e in schedule[:k] if e != "add"]) * h, **measured_row(prev), **out,
                  **dcm_prediction_error(m, out, eta)})
        prev = m
    assert list(rec.columns) == list(spec.columns)
    for name, col in spec.columns.items():
        assert np.array_equal(np.array(rec.columns[name]), np.array(col), equal_nan=True), name
        assert all(type(v) is float for v in rec.columns[name])
