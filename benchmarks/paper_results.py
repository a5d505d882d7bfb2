"""The paper's three experiments in both modes, and the push-scale scans (LIP and DART).

Prints Markdown tables (the README's "Results" section is made with this script):

1. co-simulation (FMU + fmpy + DART HRP-4) of push_recovery, obstacle, mixed in
   the standard and non-convex modes;
2. for the paper's push (same timing, force scaled by s), on the ideal LIP
   (ismpc_core alone) and in DART (default settings and variants): whether the
   robot recovered, how many samples the paper's QP was infeasible (a fallback
   QP gave the references), and whether a footstep went to K2/K3.

Cell notation: ``ok`` recovered / ``falls``; ``/n`` samples with an infeasible
QP; ``x`` at least one crossing step (K2/K3).

    .venv/bin/python benchmarks/paper_results.py [--no-dart-scan] [--variants]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.master import run_cosim  # noqa: E402
from cosim.scenario import Scenario, load_scenario  # noqa: E402
from cosim.summary import summarize  # noqa: E402
from ismpc_core import ISMPC, FootstepPlan, ISMPCParams  # noqa: E402
from ismpc_core.lip_sim import Kick, simulate_lip  # noqa: E402

SCALES = [0.5, 0.6, 0.7, 0.75, 0.78, 0.8, 0.85, 0.9, 1.0]
MASS = 40.05  # kg, the HRP-4 model
#: DART variants of the scan: (label, scenario [params] overrides, push body or None = the scenario's,
#: plant whole-body controller)
VARIANTS = [
    ("DART (torque WBC, the default)", {}, None, "torque"),
    ("DART torque, direct crossing swing", {"crossing_swing": "direct"}, None, "torque"),
    ("DART torque, push on the pelvis", {}, "body", "torque"),
    ("DART velocity WBC", {}, None, "velocity"),
    ("DART velocity, step_height 0.03", {"step_height": 0.03}, None, "velocity"),
    ("DART velocity, direct crossing swing, step_height 0.03", {"step_height": 0.03, "crossing_swing": "direct"},
     None, "velocity"),
]


def scaled(sc: Scenario, s: float, body: str | None = None, params: dict | None = None,
           controller: str | None = None) -> Scenario:
    """``sc`` with every push force scaled by ``s`` (optionally on another body, with more [params],
    another plant controller)."""
    return sc.with_pushes_scaled(s, body).with_settings(params, {"controller": controller} if controller else None)


def cell(recovered: bool, infeasible: int, crossing: bool) -> str:
    return ("ok" if recovered else "falls") + (f"/{infeasible}" if infeasible else "") + (" x" if crossing else "")


def lip_cell(mode: str, s: float) -> str:
    """The paper's push scaled by ``s`` on the ideal LIP with the plant's initial feet and CoM height."""
    p = ISMPCParams(com_height=0.724)
    plan = FootstepPlan.from_walk(p, 0.2, 0.0, 10, "left", (0.007, 0.1016), (0.007, -0.1016))
    mpc = ISMPC(p, plan, mode=mode)
    push = load_scenario("push_recovery").pushes[0]
    n = int(round(push.duration / p.sampling_time))
    dv = np.array(push.force[:2]) * s * p.sampling_time / MASS
    run = simulate_lip(mpc, plan.end_time + 1.0, [Kick(push.time + i * p.sampling_time, tuple(dv)) for i in range(n)])
    ok = bool(np.linalg.norm(run.outputs[-1].dcm - run.zmp[-1]) < 0.05)
    bad = sum(o.status != "optimal" for o in run.outputs)
    cross = any(o.support_regions[o.used_index].kind in ("K2", "K3") for o in run.outputs
                if o.time >= push.time and o.used_index is not None and o.support_regions)
    return cell(ok, bad, cross)


def dart_cell(base: Scenario, mode: str, s: float, params: dict, body: str | None, controller: str) -> str:
    r = summarize(run_cosim(scaled(base, s, body, params, controller), mode=mode))
    return cell(r["completed"], r["qp_infeasible_count"], r["crossing_steps"] > 0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-dart-scan", action="store_true")
    ap.add_argument("--variants", action="store_true", help="also the DART variants (VARIANTS)")
    a = ap.parse_args()
    print("| scenario | mode | completed | fell at [s] | infeasible samples (sole / relaxed) | steps "
          "| crossing steps | obstacle contacts | min clearance [m] | RTF |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in ("push_recovery", "obstacle", "mixed"):
        for mode in ("standard", "nonconvex"):
            s = summarize(run_cosim(load_scenario(name), mode=mode))
            clr = s["min_obstacle_clearance"]
            fb = s["fallback_samples"]
            print(f"| {name} | {mode} | {s['completed']} | {s['fall_time'] if s['fall_time'] is None else round(s['fall_time'], 2)} "
                  f"| {s['qp_infeasible_count']} ({fb['sole']} / {fb['relaxed']}) | {s['steps_taken']} "
                  f"| {s['crossing_steps']} | {s['obstacle_contacts']} "
                  f"| {'-' if clr is None else f'{clr:.3f}'} | {s['real_time_factor']:.1f} |")
    print()
    print("| push scale | " + " | ".join(str(x) for x in SCALES) + " |")
    print("|---|" + "---|" * len(SCALES))
    for mode in ("standard", "nonconvex"):
        print(f"| LIP {mode} | " + " | ".join(lip_cell(mode, x) for x in SCALES) + " |", flush=True)
    if a.no_dart_scan:
        return
    base = load_scenario("push_recovery")
    for label, params, body, controller in VARIANTS if a.variants else VARIANTS[:1]:
        for mode in ("standard", "nonconvex"):
            cells = [dart_cell(base, mode, x, params, body, controller) for x in SCALES]
            print(f"| {label}: {mode} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
