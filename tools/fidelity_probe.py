"""One co-simulation run with plant / generator overrides, printed as one JSON line (issue #17).

A measurement tool for the plant-fidelity levers, not part of the test run:

    python tools/fidelity_probe.py push_recovery --mode nonconvex --push-scale 0.87 \\
        [--timing] [--gains '{"w_momentum": 1.0}'] [--plant '{"..": ..}'] [--params '{"..": ..}']

``--gains`` overrides ``IDGains`` fields (the torque whole-body QP), ``--plant`` other
``PlantConfig`` fields, ``--params`` the scenario's ``[params]`` (FMU parameters).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.fmu_host import ensure_fmu  # noqa: E402
from cosim.master import plant_config_of, run_cosim  # noqa: E402
from cosim.scenario import load_scenario  # noqa: E402
from cosim.summary import summarize  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario")
    ap.add_argument("--mode", default="nonconvex", choices=("nonconvex", "standard"))
    ap.add_argument("--push-scale", type=float, default=1.0)
    ap.add_argument("--timing", action="store_true")
    ap.add_argument("--gains", default="{}", help="IDGains overrides (JSON object)")
    ap.add_argument("--plant", default="{}", help="PlantConfig overrides (JSON object)")
    ap.add_argument("--params", default="{}", help="[params] overrides (JSON object)")
    ap.add_argument("--duration", type=float, default=None, help="stop the scenario here [s]")
    ap.add_argument("--csv", default=None, help="write log.csv here")
    a = ap.parse_args(argv)
    sc = load_scenario(a.scenario).with_pushes_scaled(a.push_scale)
    params = json.loads(a.params)
    if a.timing:
        params["timing_adaptation"] = True
    sc = sc.with_settings(params=params)
    if a.duration is not None:
        sc = dataclasses.replace(sc, duration=a.duration)
    cfg = plant_config_of(sc.plant)
    cfg = dataclasses.replace(cfg, **json.loads(a.plant))
    cfg = dataclasses.replace(cfg, id_gains=dataclasses.replace(cfg.id_gains, **json.loads(a.gains)))
    run = run_cosim(sc, mode=a.mode, fmu_path=ensure_fmu(), plant_config=cfg)
    s = summarize(run)
    if a.csv:
        run.log.write_csv(Path(a.csv))
    fid = s["plant_fidelity"]
    print(json.dumps({
        "scale": a.push_scale, "variant": s["variant"], "completed": s["completed"], "fall_time": s["fall_time"],
        "infeasible": s["qp_infeasible_count"], "crossing": s["crossing_steps"], "steps": s["steps_taken"],
        "fid_max_mm": round(1e3 * fid["max_m"], 2),
        "fid_per_ss_mm": [(f["step"], round(1e3 * f["sum_abs_dcm_err_m"], 2)) for f in fid["per_single_support"]],
        "jl": round(s["joint_limit_violation"]["max_rad"], 4), "sole_sole": s["sole_sole_contacts"],
        "obst": s["obstacle_contacts"], "rtf": round(s["real_time_factor"] or 0, 2),
        "plant_ms": round(s["plant_step_ms"], 3),
        "gains": json.loads(a.gains), "plant": json.loads(a.plant), "params": params,
    }))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
