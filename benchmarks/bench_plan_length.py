"""Per-sample cost against the plan's length, through the FMU (issue 13, item 2).

Median ``fmi2DoStep`` (one MPC sample, standing start, non-convex mode) for straight walks of
several lengths, the lengths interleaved over rounds so that the machine's load hits them
alike; then the initialization time and a few steps of the longest accepted plan. Prints JSON.

    .venv/bin/python benchmarks/bench_plan_length.py [--fmu dist/NonConvexISMPC.fmu] [--rounds 5] [--longest 100000]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.fmu_host import FMUComponent, ensure_fmu  # noqa: E402


def median_step_ms(fmu: Path, n_steps: int, samples: int) -> tuple[float, float]:
    """(initialization [s], median doStep [ms]) of one instance."""
    with FMUComponent(fmu, instance_name=f"bench_{n_steps}") as c:
        c.set({"n_steps": n_steps})
        t0 = time.perf_counter()
        c.initialize()
        init_s = time.perf_counter() - t0
        times = []
        for k in range(samples):
            t0 = time.perf_counter()
            c.do_step(0.01 * k, 0.01)
            times.append(time.perf_counter() - t0)
    return init_s, 1e3 * float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmu", default=None)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--longest", type=int, default=100_000, help="steps of the long plan (0: skip it)")
    a = ap.parse_args()
    fmu = ensure_fmu(a.fmu)
    lengths = (12, 100, 1000)
    medians: dict[int, list[float]] = {n: [] for n in lengths}
    for _ in range(a.rounds):
        for n in lengths:
            medians[n].append(median_step_ms(fmu, n, a.samples)[1])
    out = {f"doStep_ms_median_{n}_steps": float(np.median(v)) for n, v in medians.items()}
    out["ratio_1000_to_12"] = out["doStep_ms_median_1000_steps"] / out["doStep_ms_median_12_steps"]
    if a.longest:
        init_s, step_ms = median_step_ms(fmu, a.longest, 20)
        out.update({f"init_s_{a.longest}_steps": init_s, f"doStep_ms_median_{a.longest}_steps": step_ms})
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
