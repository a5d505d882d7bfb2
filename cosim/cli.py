"""``ismpc-cosim``: co-simulate the gait-generator FMU against the DART HRP-4 plant.

    ismpc-cosim run SCENARIO [--mode nonconvex|standard] [--out DIR] [--fmu PATH] [--no-plots]
    ismpc-cosim compare SCENARIO [--out DIR] [--fmu PATH] [--no-plots]
    ismpc-cosim list

SCENARIO is a built-in name (``ismpc-cosim list``) or a TOML file (format:
README, ``cosim/scenario.py``). Exit code 0 when the run completed, even if
the robot fell (that is a result, see ``summary.json``); 2 for a bad scenario
file or command line (also parameters the FMU rejects: its message names the
parameter); 3 for a missing dependency or an FMU that cannot be built
or loaded.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from . import CONTROLLERS


def _progress(desc: str, total: float):
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, bar_format="{desc}: {n:.1f}/{total:.1f} s simulated |{bar}| {elapsed}")
    state = {"last": 0.0}

    def update(t: float, total: float) -> None:
        if t - state["last"] >= 0.1 or t >= total - 1e-9:
            bar.update(t - state["last"])
            state["last"] = t

    return bar, update


def _run_one(scenario, mode: str | None, out: Path, fmu: str | None, plots: bool) -> dict[str, Any]:
    from .master import run_cosim
    from .summary import summarize

    bar, update = _progress(f"{scenario.name} ({mode or scenario.mode})", scenario.duration)
    try:
        run = run_cosim(scenario, mode=mode, fmu_path=fmu, progress=update)
    finally:
        bar.close()
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(run)
    run.log.write_csv(out / "log.csv")
    if plots:
        from .plots import all_plots

        summary["plots"] = [str(p) for p in all_plots(run, out)]
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return {"run": run, "summary": summary}


def _table(summaries: list[dict[str, Any]]) -> str:
    keys = ["mode", "controller", "completed", "fell", "fall_time", "qp_infeasible_count", "first_infeasible_time",
            "steps_taken", "crossing_steps", "obstacle_contacts", "min_obstacle_clearance", "real_time_factor"]
    rows = [keys] + [[_fmt(s.get(k)) for k in keys] for s in summaries]
    widths = [max(len(r[i]) for r in rows) for i in range(len(keys))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in rows)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="ismpc-cosim", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="co-simulate one scenario")
    r.add_argument("scenario")
    r.add_argument("--mode", choices=["nonconvex", "standard"], default=None)
    r.add_argument("--out", default=None, help="output folder (default out/SCENARIO_MODE)")
    r.add_argument("--fmu", default=None, help="FMU to use (default dist/NonConvexISMPC.fmu, (re)built when missing or older than the sources)")
    r.add_argument("--no-plots", action="store_true")
    c = sub.add_parser("compare", help="both modes, side-by-side plots and a table")
    c.add_argument("scenario")
    c.add_argument("--out", default=None, help="output folder (default out/SCENARIO_compare)")
    c.add_argument("--fmu", default=None)
    c.add_argument("--no-plots", action="store_true")
    for p in (r, c):
        p.add_argument("--controller", choices=list(CONTROLLERS), default=None,
                       help="plant whole-body controller (default: the scenario's [plant] controller, else torque)")
        p.add_argument("--push-scale", type=float, default=None, metavar="S",
                       help="multiply every push force by S (same timing), e.g. 0.78 for the band in which the "
                            "paper's push-recovery mechanism shows in DART (README: Results)")
    sub.add_parser("list", help="the built-in scenarios")
    args = ap.parse_args(argv)

    try:
        from .scenario import ScenarioError, builtin_names, load_scenario
    except ImportError as e:  # a missing dependency of the project itself
        print(f"ismpc-cosim: missing dependency: {e.name} (pip install -e .)", file=sys.stderr)
        return 3
    if args.cmd == "list":
        for name in builtin_names():
            sc = load_scenario(name)
            print(f"{name:16s} {sc.duration:5.1f} s, {len(sc.pushes)} push(es), {len(sc.obstacles)} obstacle(s)")
        return 0
    try:
        scenario = load_scenario(args.scenario)
        if args.controller is not None:
            scenario = scenario.with_settings(plant={"controller": args.controller})
        if args.push_scale is not None:
            if not (args.push_scale >= 0.0 and args.push_scale < float("inf")):
                raise ScenarioError(f"--push-scale: must be a finite number >= 0, got {args.push_scale!r}")
            scenario = scenario.with_pushes_scaled(args.push_scale)
    except ScenarioError as e:
        print(f"ismpc-cosim: bad scenario: {e}", file=sys.stderr)
        return 2
    try:
        from .fmu_host import FMUError, FMUParameterError
        from .master import CosimError

        if args.cmd == "run":
            mode = args.mode or scenario.mode
            out = Path(args.out or f"out/{scenario.name}_{mode}")
            res = _run_one(scenario, args.mode, out, args.fmu, not args.no_plots)
            print(json.dumps({k: v for k, v in res["summary"].items() if k != "footsteps"}, indent=2))
            print(f"results in {out}/")
            return 0
        out = Path(args.out or f"out/{scenario.name}_compare")
        results = [_run_one(scenario, m, out / m, args.fmu, not args.no_plots) for m in ("standard", "nonconvex")]
        summaries = [x["summary"] for x in results]
        table = _table(summaries)
        if not args.no_plots:
            from .plots import com_zmp

            com_zmp([x["run"] for x in results], out / "com_zmp_compare.png")
        (out / "compare.json").write_text(json.dumps(summaries, indent=2))
        (out / "compare.txt").write_text(table + "\n")
        print(table)
        print(f"results in {out}/")
        return 0
    except ModuleNotFoundError as e:
        print(f"ismpc-cosim: missing dependency: {e.name} (pip install -e .)", file=sys.stderr)
        return 3
    except FMUParameterError as e:  # the scenario's [params] (or plan): the user's to fix
        print(f"ismpc-cosim: bad scenario: the FMU rejected its parameters: {e}", file=sys.stderr)
        return 2
    except FMUError as e:
        print(f"ismpc-cosim: {e}", file=sys.stderr)
        return 3
    except CosimError as e:
        print(f"ismpc-cosim: run stopped: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
