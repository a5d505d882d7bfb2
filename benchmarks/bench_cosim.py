"""Real-time factor of the full closed loop (FMU through fmpy + DART HRP-4 plant).

Runs a scenario (default ``push_recovery``, the paper's full push, which falls in DART at
about 5.8 s) several times and prints JSON: the median real-time factor (simulated s per
wall s of the stepping loop), and the shares of the wall time spent in the FMU's doStep (the
MPC) and in the plant (whole-body control + DART), per 10 ms sample.

``--set issue17`` runs instead the runs issue #17's ">= 4x real time" is read on: the plain
walk, the pushes the non-convex scheme recovers in DART (0.87x, 0.89x; 0.89x with step timing),
standard at 0.7x, the obstacle course and the mixed scenario at 0.65x, plus the full push; it
prints one row per run (median of ``--repeat``) and the smallest RTF of the completing runs.

    .venv/bin/python benchmarks/bench_cosim.py [--scenario push_recovery] [--mode nonconvex] [--repeat 3]
        [--push-scale 0.89] [--timing]
    .venv/bin/python benchmarks/bench_cosim.py --set issue17 [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.master import run_cosim  # noqa: E402
from cosim.scenario import Scenario, load_scenario  # noqa: E402
from cosim.summary import summarize  # noqa: E402

#: (label, scenario, mode, push scale, step timing) of ``--set issue17``
ISSUE17_RUNS: tuple[tuple[str, str, str | None, float, bool], ...] = (
    ("plain walk", "push_recovery", "nonconvex", 0.0, False),
    ("0.87x nonconvex", "push_recovery", "nonconvex", 0.87, False),
    ("0.89x nonconvex", "push_recovery", "nonconvex", 0.89, False),
    ("0.89x nonconvex+timing", "push_recovery", "nonconvex", 0.89, True),
    ("0.7x standard", "push_recovery", "standard", 0.7, False),
    ("obstacle", "obstacle", None, 1.0, False),
    ("mixed 0.65x", "mixed", None, 0.65, False),
    ("full push (falls)", "push_recovery", "nonconvex", 1.0, False),
)


def scenario(name: str, push_scale: float, timing: bool, controller: str | None) -> Scenario:
    """The scenario with its pushes scaled, step timing on if asked, and another plant controller."""
    sc = load_scenario(name)
    if push_scale == 0.0:  # a plain walk: no pushes at all (not pushes of zero force)
        sc = dataclasses.replace(sc, pushes=())
    elif push_scale != 1.0:
        sc = sc.with_pushes_scaled(push_scale)
    if timing:
        sc = sc.with_settings(params={"timing_adaptation": True})
    if controller:
        sc = sc.with_settings(plant={"controller": controller})
    return sc


def measure(sc: Scenario, mode: str | None, repeat: int, fmu: str | None) -> dict:
    """``repeat`` runs: each run's numbers and their medians."""
    rows = []
    for _ in range(repeat):
        run = run_cosim(sc, mode=mode, fmu_path=fmu)
        s = summarize(run)
        n = len(run.log)
        rows.append({
            "rtf": s["real_time_factor"], "wall_s": s["wall_s"], "simulated_s": s["simulated_s"],
            "fmu_ms_per_step": 1e3 * run.fmu_s / n, "plant_ms_per_step": 1e3 * run.plant_s / n,
            "fmu_share": run.fmu_s / run.wall_s, "plant_share": run.plant_s / run.wall_s,
            "mpc_ms_median": s["mpc_ms"]["median"], "fell": s["fell"],
        })
    med = {k: float(np.median([r[k] for r in rows])) for k in rows[0] if k != "fell"}
    return {"scenario": sc.name, "mode": mode or sc.mode, "controller": s["controller"], "repeat": repeat,
            "median": med, "fell": any(r["fell"] for r in rows), "runs": rows}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="push_recovery")
    ap.add_argument("--mode", default=None)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--push-scale", type=float, default=1.0, help="scale the scenario's pushes")
    ap.add_argument("--timing", action="store_true", help="step-timing adaptation on")
    ap.add_argument("--set", choices=("issue17",), default=None, help="a set of runs instead of one")
    ap.add_argument("--fmu", default=None)
    ap.add_argument("--controller", default=None, help="plant controller (default: the scenario's, else torque)")
    a = ap.parse_args()
    if a.set is None:
        sc = scenario(a.scenario, a.push_scale, a.timing, a.controller)
        print(json.dumps(measure(sc, a.mode, a.repeat, a.fmu), indent=2))
        return
    if (a.scenario, a.mode, a.push_scale, a.timing) != ("push_recovery", None, 1.0, False):
        ap.error("--set runs its own scenarios: drop --scenario / --mode / --push-scale / --timing")
    table = []
    for label, name, mode, scale, timing in ISSUE17_RUNS:
        r = measure(scenario(name, scale, timing, a.controller), mode, a.repeat, a.fmu)
        m = r["median"]
        table.append({"run": label, "rtf": round(m["rtf"], 3), "fell": r["fell"],
                      "fmu_ms": round(m["fmu_ms_per_step"], 3), "plant_ms": round(m["plant_ms_per_step"], 3),
                      "rtfs": [round(x["rtf"], 3) for x in r["runs"]]})
        print(json.dumps(table[-1]), flush=True)
    completing = [row["rtf"] for row in table if not row["fell"]]
    print(json.dumps({"set": a.set, "repeat": a.repeat, "min_rtf_completing": min(completing) if completing else None}))


if __name__ == "__main__":
    main()
