"""Real-time factor of the full closed loop (FMU through fmpy + DART HRP-4 plant).

Runs a scenario (default ``push_recovery``) several times and prints JSON: the
median real-time factor (simulated s per wall s), and the shares of the wall
time spent in the FMU's doStep (the MPC) and in the plant (whole-body control
+ DART), per 10 ms sample.

    .venv/bin/python benchmarks/bench_cosim.py [--scenario push_recovery] [--mode nonconvex] [--repeat 3]
        [--push-scale 0.89]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.master import run_cosim  # noqa: E402
from cosim.scenario import load_scenario  # noqa: E402
from cosim.summary import summarize  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="push_recovery")
    ap.add_argument("--mode", default=None)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--fmu", default=None)
    ap.add_argument("--controller", default=None, help="plant controller (default: the scenario's, else torque)")
    ap.add_argument("--push-scale", type=float, default=None,
                    help="scale the scenario's pushes (e.g. 0.89: the largest push_recovery recovers in DART)")
    a = ap.parse_args()
    sc = load_scenario(a.scenario)
    if a.push_scale is not None:
        sc = sc.with_pushes_scaled(a.push_scale)
    if a.controller:
        sc = sc.with_settings(plant={"controller": a.controller})
    rows = []
    for _ in range(a.repeat):
        run = run_cosim(sc, mode=a.mode, fmu_path=a.fmu)
        s = summarize(run)
        n = len(run.log)
        rows.append({
            "rtf": s["real_time_factor"], "wall_s": s["wall_s"], "simulated_s": s["simulated_s"],
            "fmu_ms_per_step": 1e3 * run.fmu_s / n, "plant_ms_per_step": 1e3 * run.plant_s / n,
            "fmu_share": run.fmu_s / run.wall_s, "plant_share": run.plant_s / run.wall_s,
            "mpc_ms_median": s["mpc_ms"]["median"], "fell": s["fell"],
        })
    med = {k: float(np.median([r[k] for r in rows])) for k in rows[0] if k != "fell"}
    print(json.dumps({"scenario": sc.name, "mode": a.mode or sc.mode, "controller": s["controller"],
                      "repeat": a.repeat, "median": med,
                      "runs": rows}, indent=2))


if __name__ == "__main__":
    main()
