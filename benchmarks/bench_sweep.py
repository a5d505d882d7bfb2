"""Wall time of a LIP sweep and the local engine's parallel efficiency (JSON on stdout).

    python benchmarks/bench_sweep.py [--directions 4] [--variants standard,nonconvex]
                                     [--tolerance 0.5] [--workers 1,2] [--repeat 1] [--at-push-direction]

Each sweep runs with ``--workers`` 1, then 2 (interleaved when repeated), into a fresh folder;
the parallel efficiency of n workers is ``T_1 / (n T_n)`` (medians). ``runs_cpu_s`` sums the
runs' own CPU time (``cpu_s`` of each record), the wall time the runs would take on one idle
core. The machine's load
averages (``os.getloadavg``) before and after each sweep are reported alongside: on a shared
VM other tenants' load shows up as a lower efficiency, which the numbers should be read with.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.cli import parse_variants  # noqa: E402
from cosim.fmu_host import ensure_fmu  # noqa: E402
from cosim.scenario import load_scenario  # noqa: E402
from cosim.sweep import SweepConfig, push_direction_deg, ratios, sweep  # noqa: E402
from cosim.sweep_engines import LocalEngine  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="push_recovery")
    ap.add_argument("--directions", type=int, default=4)
    ap.add_argument("--variants", default="standard,nonconvex")
    ap.add_argument("--tolerance", type=float, default=0.5)
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--at-push-direction", action="store_true",
                    help="the directions start at the scenario's own push direction (e.g. --directions 1: only it)")
    args = ap.parse_args()
    fmu = str(ensure_fmu())
    sc = load_scenario(args.scenario)
    cfg = SweepConfig(sc, plant="lip", directions=args.directions, variants=parse_variants(args.variants, False),
                      tolerance_Ns=args.tolerance, fmu_path=fmu,
                      offset_deg=push_direction_deg(sc) if args.at_push_direction else 0.0)
    counts = [int(w) for w in args.workers.split(",")]
    walls: dict[int, list[float]] = {n: [] for n in counts}
    runs: dict[int, list[dict]] = {n: [] for n in counts}
    for _ in range(args.repeat):
        for n in counts:
            with tempfile.TemporaryDirectory(prefix="bench_sweep_") as out:
                load0 = os.getloadavg()
                t0 = time.perf_counter()
                s = sweep(cfg, LocalEngine(n), out, progress=False, plot=False)
                wall = time.perf_counter() - t0
                walls[n].append(wall)
                cpu = sum(json.loads(x).get("cpu_s", 0.0) for x in (Path(out) / "runs.jsonl").read_text().splitlines())
                runs[n].append({"wall_s": wall, "runs": s["runs_executed"], "runs_cpu_s": cpu, "load_before": load0,
                                "load_after": os.getloadavg(), "results": s["results"]})
    med = {n: statistics.median(w) for n, w in walls.items()}
    base = counts[0]
    same = all(r["results"] == runs[base][0]["results"] for n in counts for r in runs[n])
    print(json.dumps({
        "scenario": args.scenario, "directions": args.directions, "variants": args.variants,
        "tolerance_Ns": args.tolerance, "cpu_count": os.cpu_count(),
        "median_wall_s": {str(n): med[n] for n in counts},
        "parallel_efficiency": {str(n): med[base] * base / (n * med[n]) for n in counts},
        "results_identical_across_worker_counts": same,
        "results": runs[base][0]["results"], "ratios": ratios(runs[base][0]["results"], push_direction_deg(sc)),
        "sweeps": {str(n): [{k: v for k, v in r.items() if k != "results"} for r in runs[n]] for n in counts},
    }, indent=2))


if __name__ == "__main__":
    main()
