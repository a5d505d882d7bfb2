"""The paper's three experiments in both modes, and the push-scale scans (LIP and DART).

Prints Markdown tables (the README's "Results" section is made with this script):

1. co-simulation (FMU + fmpy + DART HRP-4) of push_recovery, obstacle, mixed in
   the standard and non-convex modes;
2. the largest fraction of the paper's push (same timing, force scaled) that
   each mode survives, on the ideal LIP (ismpc_core alone) and in DART.

    .venv/bin/python benchmarks/paper_results.py [--no-dart-scan]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.master import run_cosim  # noqa: E402
from cosim.scenario import Push, Scenario, load_scenario  # noqa: E402
from cosim.summary import summarize  # noqa: E402
from ismpc_core import ISMPC, FootstepPlan, ISMPCParams  # noqa: E402
from ismpc_core.lip_sim import Kick, simulate_lip  # noqa: E402

SCALES = [0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0]
MASS = 40.05  # kg, the HRP-4 model


def scaled(sc: Scenario, s: float) -> Scenario:
    return Scenario(**{**sc.__dict__, "pushes": tuple(Push(p.time, tuple(s * f for f in p.force), p.duration, p.body)
                                                        for p in sc.pushes)})


def lip_survives(mode: str, s: float) -> tuple[bool, bool]:
    """(recovered, crossing step taken) on the ideal LIP with the plant's initial feet and CoM height."""
    p = ISMPCParams(com_height=0.724)
    plan = FootstepPlan.from_walk(p, 0.2, 0.0, 10, "left", (0.007, 0.1016), (0.007, -0.1016))
    mpc = ISMPC(p, plan, mode=mode)
    push = load_scenario("push_recovery").pushes[0]
    n = int(round(push.duration / p.sampling_time))
    dv = np.array(push.force[:2]) * s * p.sampling_time / MASS
    run = simulate_lip(mpc, plan.end_time + 1.0, [Kick(push.time + i * p.sampling_time, tuple(dv)) for i in range(n)])
    ok = bool(np.linalg.norm(run.outputs[-1].dcm - run.zmp[-1]) < 0.05)
    return ok, any(o.selected_kind in ("K2", "K3") for o in run.outputs if o.time >= push.time)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-dart-scan", action="store_true")
    a = ap.parse_args()
    print("| scenario | mode | completed | fell at [s] | infeasible samples | steps | crossing steps "
          "| obstacle contacts | min clearance [m] | RTF |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in ("push_recovery", "obstacle", "mixed"):
        for mode in ("standard", "nonconvex"):
            s = summarize(run_cosim(load_scenario(name), mode=mode))
            clr = s["min_obstacle_clearance"]
            print(f"| {name} | {mode} | {s['completed']} | {s['fall_time'] if s['fall_time'] is None else round(s['fall_time'], 2)} "
                  f"| {s['qp_infeasible_count']} | {s['steps_taken']} | {s['crossing_steps']} | {s['obstacle_contacts']} "
                  f"| {'-' if clr is None else f'{clr:.3f}'} | {s['real_time_factor']:.1f} |")
    print()
    print("| push scale | " + " | ".join(str(x) for x in SCALES) + " |")
    print("|---|" + "---|" * len(SCALES))
    for mode in ("standard", "nonconvex"):
        cells = []
        for x in SCALES:
            ok, cross = lip_survives(mode, x)
            cells.append(("ok" + (" (K2/K3)" if cross else "")) if ok else "falls")
        print(f"| LIP {mode} | " + " | ".join(cells) + " |")
    if not a.no_dart_scan:
        base = load_scenario("push_recovery")
        for mode in ("standard", "nonconvex"):
            cells = []
            for x in SCALES:
                s = summarize(run_cosim(scaled(base, x), mode=mode))
                cells.append(("ok" + (" (K2/K3)" if s["crossing_steps"] else "")) if s["completed"] else "falls")
            print(f"| DART {mode} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
