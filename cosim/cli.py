"""``ismpc-cosim``: co-simulate the gait-generator FMU against the DART HRP-4 plant.

    ismpc-cosim run SCENARIO [--mode nonconvex|standard] [--timing] [--out DIR] [--fmu PATH] [--no-plots]
                             [--viewer html]
    ismpc-cosim compare SCENARIO [--variants V,V] [--timing] [--out DIR] [--fmu PATH] [--no-plots]
                                 [--viewer html]
    ismpc-cosim sweep SCENARIO [--plant lip|dart] [--directions N] [--variants V,V] [--timing]
                      [--workers N | --scheduler tcp://HOST:PORT] [--out DIR] [--resume] [--tolerance NS]
    ismpc-cosim list

``--timing``: the step-timing adaptation (``[params] timing_adaptation = true``, docs/timing.md).
``compare`` runs the variants side by side, by default all four: standard, standard+timing,
nonconvex, nonconvex+timing (``--variants`` narrows them; ``--timing`` keeps the +timing ones).
``--viewer html``: also write ``robot.html`` next to each ``summary.json``, a self-contained animated
3D replay of the run (``cosim.viewer``; needs the optional extra ``[viewer]``, i.e. meshcat).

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


VARIANTS = ("standard", "standard+timing", "nonconvex", "nonconvex+timing")


def parse_variants(text: str | None, timing: bool) -> list[tuple[str, bool]]:
    """``--variants a,b`` (and ``--timing``) -> [(mode, timing adaptation on)], in VARIANTS order."""
    names = list(VARIANTS) if text is None else [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in names if v not in VARIANTS]
    if bad or not names:
        raise ValueError(f"--variants: expected a comma-separated list of {', '.join(VARIANTS)}, got {text!r}")
    if timing:
        names = [v for v in names if v.endswith("+timing")]
        if not names:
            raise ValueError("--timing with --variants: none of the variants has '+timing'")
    return [(v.split("+")[0], v.endswith("+timing")) for v in VARIANTS if v in names]


def _run_one(scenario, mode: str | None, out: Path, fmu: str | None, plots: bool,
             viewer: str | None = None) -> dict[str, Any]:
    from .master import run_cosim
    from .summary import summarize, variant_label

    observers = []
    if viewer == "html":
        from .pose_log import PoseRecorder

        observers.append(PoseRecorder())
    bar, update = _progress(f"{scenario.name} ({variant_label(mode or scenario.mode, scenario.params)})",
                            scenario.duration)
    try:
        run = run_cosim(scenario, mode=mode, fmu_path=fmu, progress=update, observers=observers)
    finally:
        bar.close()
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(run)
    run.log.write_csv(out / "log.csv")
    if observers:
        from .viewer import write_replay

        summary["replay"] = str(write_replay(run, observers[0].poses(), out / "robot.html"))
    if plots:
        from .plots import all_plots

        summary["plots"] = [str(p) for p in all_plots(run, out)]
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return {"run": run, "summary": summary}


def _table(summaries: list[dict[str, Any]]) -> str:
    """One column per variant (the runs side by side), one row per summary field."""
    keys = ["variant", "controller", "completed", "fell", "fall_time", "qp_infeasible_count", "first_infeasible_time",
            "steps_taken", "crossing_steps", "timing_adaptations", "obstacle_contacts", "min_obstacle_clearance",
            "real_time_factor"]
    rows = [[k] + [_fmt(s.get(k)) for s in summaries] for k in keys]
    widths = [max(len(r[i]) for r in rows) for i in range(len(summaries) + 1)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3f}"
    if isinstance(v, dict) and "count" in v:  # timing_adaptations
        return f"{v['count']} (max {v['max_shortening_s']:.2f} s)" if v["count"] else "0"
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
    c = sub.add_parser("compare", help="the variants side by side: a table and plots")
    c.add_argument("scenario")
    c.add_argument("--variants", default=None, metavar="V,V",
                   help=f"comma-separated, of {', '.join(VARIANTS)} (default: all four)")
    c.add_argument("--out", default=None, help="output folder (default out/SCENARIO_compare)")
    c.add_argument("--fmu", default=None)
    c.add_argument("--no-plots", action="store_true")
    for p in (r, c):
        p.add_argument("--controller", choices=list(CONTROLLERS), default=None,
                       help="plant whole-body controller (default: the scenario's [plant] controller, else torque)")
        p.add_argument("--timing", action="store_true",
                       help="step-timing adaptation on (run); only the +timing variants (compare)")
        p.add_argument("--viewer", choices=["html"], default=None,
                       help="also write robot.html next to summary.json: a self-contained animated 3D replay "
                            "(needs the [viewer] extra: pip install -e '.[viewer]')")
        p.add_argument("--push-scale", type=float, default=None, metavar="S",
                       help="multiply every push force by S (same timing), e.g. 0.78 for the band in which the "
                            "paper's push-recovery mechanism shows in DART (README: Results)")
    sub.add_parser("list", help="the built-in scenarios")
    from .sweep_cli import add_parser as add_sweep_parser  # the robustness envelope (cosim/sweep*.py)

    add_sweep_parser(sub, VARIANTS)
    args = ap.parse_args(argv)
    if args.cmd == "sweep":
        from .sweep_cli import command as sweep_command

        return sweep_command(args, parse_variants)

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
        variants = parse_variants(args.variants, args.timing) if args.cmd == "compare" else None
    except ScenarioError as e:
        print(f"ismpc-cosim: bad scenario: {e}", file=sys.stderr)
        return 2
    except ValueError as e:
        print(f"ismpc-cosim: {e}", file=sys.stderr)
        return 2
    if args.viewer is not None:  # before the run, so a missing extra costs no simulation
        from .viewer import ViewerUnavailable, require_meshcat

        try:
            require_meshcat()
        except ViewerUnavailable as e:
            print(f"ismpc-cosim: missing dependency: {e}", file=sys.stderr)
            return 3
    try:
        from .fmu_host import FMUError, FMUParameterError
        from .master import CosimError

        if args.cmd == "run":
            mode = args.mode or scenario.mode
            if args.timing:
                scenario = scenario.with_settings({"timing_adaptation": True})
            out = Path(args.out or f"out/{scenario.name}_{mode}" + ("_timing" if args.timing else ""))
            res = _run_one(scenario, args.mode, out, args.fmu, not args.no_plots, args.viewer)
            print(json.dumps({k: v for k, v in res["summary"].items() if k != "footsteps"}, indent=2))
            print(f"results in {out}/")
            return 0
        out = Path(args.out or f"out/{scenario.name}_compare")
        results = [_run_one(scenario.with_settings({"timing_adaptation": t}), m, out / (m + ("_timing" if t else "")),
                            args.fmu, not args.no_plots, args.viewer) for m, t in variants]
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
