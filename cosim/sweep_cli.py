"""``ismpc-cosim sweep``: the command line of the robustness envelope (:mod:`cosim.sweep`).

    ismpc-cosim sweep SCENARIO [--plant lip|dart] [--directions N] [--variants V,V] [--timing]
                      [--workers N | --scheduler tcp://HOST:PORT] [--fmu PATH] [--out DIR]
                      [--resume] [--tolerance NS] [--no-plots]

Exit codes as for ``run``: 0 done, 2 a bad argument or scenario (the message names it), 3 a
missing dependency, an FMU that cannot be built, or a scheduler that cannot be reached; 130
interrupted (Ctrl-C: the finished runs are kept, ``--resume`` continues).
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from .sweep_run import PLANTS


def add_parser(sub: Any, variants: tuple[str, ...]) -> argparse.ArgumentParser:
    s = sub.add_parser("sweep", help="robustness envelope: the largest push recovered in each direction")
    s.add_argument("scenario")
    s.add_argument("--plant", choices=list(PLANTS), default="dart",
                   help="dart (default): recovered = completed without a fall; lip: the same FMU and master "
                        "against an ideal LIP, recovered = every QP optimal from the push on")
    s.add_argument("--directions", type=_int, default=16, metavar="N", help="push directions, 360/N deg apart (16)")
    s.add_argument("--variants", default=None, metavar="V,V",
                   help=f"comma-separated, of {', '.join(variants)} (default: all four)")
    s.add_argument("--timing", action="store_true", help="only the +timing variants")
    eng = s.add_mutually_exclusive_group()
    eng.add_argument("--workers", type=_int, default=None, metavar="N",
                     help="local processes at a time (default: the number of cores)")
    eng.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                     help="run on an existing dask.distributed scheduler (pip install '.[cluster]')")
    s.add_argument("--fmu", default=None, help="FMU (default dist/NonConvexISMPC.fmu, built once here)")
    s.add_argument("--out", default=None, help="output folder (default out/SCENARIO_sweep_PLANT)")
    s.add_argument("--resume", action="store_true", help="skip the runs already recorded in DIR/runs.jsonl")
    s.add_argument("--tolerance", type=float, default=0.5, metavar="NS",
                   help="stop bisecting when the bracket is this narrow [N s] (0.5)")
    s.add_argument("--no-plots", action="store_true", help="no envelope.png")
    return s


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def command(args: argparse.Namespace, parse_variants: Any) -> int:
    """Run ``ismpc-cosim sweep``; returns the exit code."""
    from .scenario import ScenarioError, load_scenario
    from .sweep import SweepConfig, SweepError, SweepInterrupted, sweep

    def bad(msg: str) -> int:
        print(f"ismpc-cosim sweep: {msg}", file=sys.stderr)
        return 2

    try:
        scenario = load_scenario(args.scenario)
        variants = parse_variants(args.variants, args.timing)
        if args.workers is not None and args.workers < 1:
            raise SweepError(f"--workers: must be >= 1, got {args.workers}")
        if args.scheduler is not None and not args.scheduler.startswith(("tcp://", "tls://", "inproc://", "ws://")):
            raise SweepError(f"--scheduler: expected an address like tcp://HOST:PORT, got {args.scheduler!r}")
        if not math.isfinite(args.tolerance) or args.tolerance <= 0.0:
            raise SweepError(f"--tolerance: must be a finite impulse > 0 [N s], got {args.tolerance!r}")
        cfg = SweepConfig(scenario, plant=args.plant, directions=args.directions, variants=variants,
                          tolerance_Ns=args.tolerance)
    except ScenarioError as e:
        return bad(f"bad scenario: {e}")
    except ValueError as e:  # SweepError, parse_variants
        return bad(str(e))
    out = args.out or f"out/{scenario.name}_sweep_{args.plant}"
    engine = None
    try:
        from .fmu_host import FMUError, ensure_fmu

        cfg.fmu_path = str(ensure_fmu(args.fmu).resolve())  # once, here: the workers share it
        if args.scheduler is not None:
            from .sweep_engines import DaskEngine

            engine = DaskEngine(args.scheduler)
        else:
            from .sweep_engines import LocalEngine

            engine = LocalEngine(args.workers)
        summary = sweep(cfg, engine, out, resume=args.resume, plot=not args.no_plots)
    except SweepInterrupted as e:
        print(f"ismpc-cosim sweep: {e}", file=sys.stderr)
        return 130
    except SweepError as e:
        return bad(str(e))
    except ModuleNotFoundError as e:
        print(f"ismpc-cosim sweep: missing dependency: {e.name} ({e})", file=sys.stderr)
        return 3
    except FMUError as e:
        print(f"ismpc-cosim sweep: {e}", file=sys.stderr)
        return 3
    except (OSError, TimeoutError) as e:  # the scheduler cannot be reached
        print(f"ismpc-cosim sweep: {args.scheduler or 'engine'}: {e}", file=sys.stderr)
        return 3
    finally:
        if engine is not None:
            engine.close()
    print(table(summary))
    print(f"results in {out}/ (sweep.json, sweep.csv, runs.jsonl" + ("" if args.no_plots else ", envelope.png") + ")")
    return 0


def table(summary: dict[str, Any]) -> str:
    """Largest recovered impulse [N s] per direction (rows) and variant (columns), with the ratios."""
    vs = summary["variants"]
    by = {(r["variant"], r["direction_deg"]): r for r in summary["results"]}
    dirs = sorted({r["direction_deg"] for r in summary["results"]})
    lines = [f"{summary['criterion']}", "direction_deg  " + "  ".join(f"{v:>16s}" for v in vs)]
    for d in dirs:
        lines.append(f"{d:13g}  " + "  ".join(f"{by[(v, d)]['max_impulse_Ns']:16.2f}" for v in vs))
    for v, r in summary["ratios"].items():
        sec = "-" if r["sector"] is None else f"{r['sector']:.2f}"
        lines.append(f"{v}/standard over {r['sector_directions_deg']} deg: {sec}")
    lines.append(f"{summary['runs_executed']} runs ({summary['runs_resumed']} resumed, {summary['runs_retried']} "
                 f"retried, {len(summary['failed_runs'])} failed) in {summary['wall_s']:.1f} s, "
                 f"engine {summary['engine']}, {summary['workers']} workers")
    return "\n".join(lines)
