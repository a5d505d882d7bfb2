"""Per-iteration time of the full MPC step (both axes, assembly + selection + solve).

Runs a 12-step walk on an ideal LIP (standard and non-convex modes, plus the
non-convex mode with an obstacle on the path) and prints JSON with the median
and p99 of ``MPCOutput.solve_time_s`` [ms]. Also reports the cost of the
non-convex additions (decomposition + feasibility check + selection) as a ratio
to the standard iteration, and the cost of brute-force enumeration (one QP per
sub-region) for comparison.

    .venv/bin/python benchmarks/bench_mpc.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams, Obstacle  # noqa: E402
from ismpc_core.lip_sim import simulate_lip  # noqa: E402


def _walk_times(mode, obstacles=(), repeat=3):
    p = ISMPCParams()
    plan = FootstepPlan.from_walk(p, stride_x=0.2, n_steps=12, first_swing="left")
    times = []
    for _ in range(repeat):
        mpc = ISMPC(p, plan, mode=mode)
        run = simulate_lip(mpc, plan.end_time, obstacles=obstacles)
        times += [o.solve_time_s for o in run.outputs]
    t = 1e3 * np.array(times)
    return {"median_ms": round(float(np.median(t)), 4), "p99_ms": round(float(np.percentile(t, 99)), 4),
            "samples": len(t)}


def _selection_overhead(obstacles, repeat=3):
    """Non-convex additions (decomposition + F^k per sub-region + selection), timed inside the real
    iterations of a non-convex walk, against the standard iterations of the same walk run side by
    side; and brute-force enumeration (one QP per sub-region) at the same instants."""
    p = ISMPCParams()
    plan = FootstepPlan.from_walk(p, stride_x=0.2, n_steps=12, first_swing="left")
    t_std, t_add, t_brute, n_regions = [], [], [], []
    for _ in range(repeat):
        std = ISMPC(p, plan, mode="standard")
        ncv = ISMPC(p, plan, mode="nonconvex")
        probe = ISMPC(p, plan, mode="nonconvex")

        runs = []
        for mpc in (std, ncv):
            runs.append(simulate_lip(mpc, plan.end_time, obstacles=obstacles if mpc is ncv else ()))
        t_std += [o.solve_time_s for o in runs[0].outputs if len(o.footsteps)]
        t_add += [o.selection_time_s for o in runs[1].outputs if len(o.footsteps)]
        # brute force at the states of the non-convex run
        for k, (o, c) in enumerate(zip(runs[1].outputs, runs[1].com)):
            if not len(o.footsteps) or k % 5:
                continue
            probe.state.k = k
            prev = runs[1].outputs[k - 1] if k else o
            it = probe.prepare([*prev.com_pos_ref[:2], p.com_height], [*prev.com_vel_ref[:2], 0.0],
                               prev.zmp_ref, obstacles)
            t0 = time.perf_counter()
            for i in range(len(it.regions)):
                probe.solve(it, i)
            t_brute.append(time.perf_counter() - t0)
            n_regions.append(len(it.regions))
    med = lambda a: float(np.median(a))  # noqa: E731
    return {
        "standard_iteration_ms": round(1e3 * med(t_std), 4),
        "nonconvex_additions_ms": round(1e3 * med(t_add), 4),
        "additions_over_standard": round(med(t_add) / med(t_std), 4),
        "brute_force_ms": round(1e3 * med(t_brute), 4),
        "brute_force_over_additions": round(med(t_brute) / med(t_add), 1),
        "median_subregions": med(n_regions),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    p = ISMPCParams()
    plan = FootstepPlan.from_walk(p, stride_x=0.2, n_steps=12, first_swing="left")
    obstacle = [Obstacle(center=plan.steps[3].target, size=(0.04, 0.07))]
    out = {
        "standard": _walk_times("standard", repeat=a.repeat),
        "nonconvex": _walk_times("nonconvex", repeat=a.repeat),
        "nonconvex_obstacle": _walk_times("nonconvex", obstacle, repeat=a.repeat),
        "selection_cost_no_obstacle": _selection_overhead((), a.repeat),
        "selection_cost_obstacle": _selection_overhead(obstacle, a.repeat),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
