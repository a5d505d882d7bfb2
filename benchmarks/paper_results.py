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
    .venv/bin/python benchmarks/paper_results.py --timing [--no-dart-scan]   # the four compare variants
    .venv/bin/python benchmarks/paper_results.py --fidelity [--jobs 2]        # issue #17: LIP vs DART, four variants
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.lip_run import run_scenario_lip  # noqa: E402
from cosim.master import DART_CROSSING_SWING, DART_SWING_MAX_ACCEL, run_cosim  # noqa: E402
from cosim.scenario import Scenario, load_scenario  # noqa: E402
from cosim.summary import summarize  # noqa: E402

SCALES = [0.5, 0.6, 0.7, 0.75, 0.78, 0.8, 0.85, 0.9, 1.0]
#: the plant-fidelity scan (issue #17): the README's scales and the claim's 0.87, 0.95
FIDELITY_SCALES = [0.5, 0.6, 0.7, 0.75, 0.78, 0.8, 0.85, 0.87, 0.9, 0.95, 1.0]
TIMING_SCALES = [0.8, 0.85, 0.9, 0.95, 1.0, 1.1, 1.2, 1.25, 1.3]
#: the swing settings the co-simulation gives the DART plant (cosim.master), for LIP rows alike
DART_SWING = {"crossing_swing": DART_CROSSING_SWING, "swing_max_accel": DART_SWING_MAX_ACCEL}
#: the compare variants: (label, mode, [params])
MODES = [("standard", "standard", {}), ("standard+timing", "standard", {"timing_adaptation": True}),
         ("nonconvex", "nonconvex", {}), ("nonconvex+timing", "nonconvex", {"timing_adaptation": True})]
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


def lip_cell(name: str, mode: str, s: float, params: dict | None = None) -> str:
    """Scenario ``name``'s pushes scaled by ``s`` on the ideal LIP (cosim.lip_run: the plant's initial
    feet and CoM height); ``ok`` = standing at the end (``/n``: samples that needed a fallback QP);
    ``T=`` the shortest adapted single support [s]."""
    r = run_scenario_lip(load_scenario(name).with_pushes_scaled(s), mode, params)
    ss = r.adapted_single_supports
    return cell(r.standing, r.infeasible_samples, r.crossing) + (f" T={min(ss.values()):.2f}" if ss else "")


def dart_cell(base: Scenario, mode: str, s: float, params: dict, body: str | None, controller: str) -> str:
    r = summarize(run_cosim(scaled(base, s, body, params, controller), mode=mode))
    return cell(r["completed"], r["qp_infeasible_count"], r["crossing_steps"] > 0)


def fidelity_cell(name: str, mode: str, s: float, params: dict) -> str:
    """A DART cell of the fidelity scan: as :func:`dart_cell`, with ``T=`` the shortest adapted single
    support [s], ``jl=`` the joint-limit excess [rad] where it is >= 0.02, and ``fid=`` the run's
    largest per-single-support sum of |dcm_err| [mm] (summary.json's ``plant_fidelity``)."""
    r = summarize(run_cosim(scaled(load_scenario(name), s, None, params, "torque"), mode=mode))
    out = cell(r["completed"], r["qp_infeasible_count"], r["crossing_steps"] > 0)
    if r["timing_adaptations"]["count"]:
        t_ss = load_scenario(name).ismpc_params().single_support_duration  # the planned single support [s]
        out += f" T={t_ss - r['timing_adaptations']['max_shortening_s']:.2f}"
    if r["joint_limit_violation"]["max_rad"] >= 0.02:
        out += f" jl={r['joint_limit_violation']['max_rad']:.2f}"
    if name == "mixed":
        out += f" oc={r['obstacle_contacts']}"
    return out + f" fid={1e3 * r['plant_fidelity']['max_m']:.0f}"


def fidelity_tables(no_dart: bool, jobs: int) -> None:
    """Issue #17: the four compare variants on the LIP and in DART (the co-simulation's defaults),
    push_recovery scaled by FIDELITY_SCALES; DART cells run ``jobs`` at a time."""
    print("| push scale | " + " | ".join(str(x) for x in FIDELITY_SCALES) + " |")
    print("|---|" + "---|" * len(FIDELITY_SCALES))
    for label, mode, params in MODES:
        cells = [lip_cell("push_recovery", mode, x, params) for x in FIDELITY_SCALES]
        print(f"| LIP push_recovery: {label} | " + " | ".join(cells) + " |", flush=True)
    for label, mode, params in MODES:  # the LIP with the swing DART is driven with (its reach model cuts too)
        cells = [lip_cell("push_recovery", mode, x, {**DART_SWING, **params}) for x in FIDELITY_SCALES]
        print(f"| LIP push_recovery, DART's swing: {label} | " + " | ".join(cells) + " |", flush=True)
    if no_dart:
        return
    with ProcessPoolExecutor(max(1, jobs)) as ex:
        rows = [(label, [ex.submit(fidelity_cell, "push_recovery", mode, x, params) for x in FIDELITY_SCALES])
                for label, mode, params in MODES]
        for label, futures in rows:
            print(f"| DART push_recovery: {label} | " + " | ".join(f.result() for f in futures) + " |", flush=True)
        mixed = [(label, ex.submit(fidelity_cell, "mixed", mode, 1.0, params)) for label, mode, params in MODES]
        for label, f in mixed:
            print(f"| DART mixed (full pushes): {label} | {f.result()} |", flush=True)


def timing_tables(no_dart: bool) -> None:
    """Push-scale scans of the four compare variants (TIMING_SCALES)."""
    print("| push scale | " + " | ".join(str(x) for x in TIMING_SCALES) + " |")
    print("|---|" + "---|" * len(TIMING_SCALES))
    for name in ("push_recovery", "mixed"):
        for extra in ({}, {"swing_max_speed": 2.5}, {"crossing_swing": "direct"}):
            tag = "".join(f", {k} {v}" for k, v in extra.items())
            for label, mode, params in MODES:
                cells = [lip_cell(name, mode, x, {**params, **extra}) for x in TIMING_SCALES]
                print(f"| LIP {name}{tag}: {label} | " + " | ".join(cells) + " |", flush=True)
    if no_dart:
        return
    for extra in ({}, {"crossing_swing": "direct"}):
        tag = "".join(f", {k} {v}" for k, v in extra.items())
        for label, mode, params in MODES:
            cells = [dart_cell(load_scenario("push_recovery"), mode, x, {**params, **extra}, None, "torque")
                     for x in TIMING_SCALES]
            print(f"| DART push_recovery{tag}: {label} | " + " | ".join(cells) + " |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-dart-scan", action="store_true")
    ap.add_argument("--variants", action="store_true", help="also the DART variants (VARIANTS)")
    ap.add_argument("--timing", action="store_true",
                    help="only the four compare variants (with and without the step-timing adaptation): LIP "
                         "scans of push_recovery and mixed, DART scans with the default and the direct crossing swing")
    ap.add_argument("--fidelity", action="store_true",
                    help="issue #17: push_recovery scaled 0.5-1.0 on the LIP and in DART, the four compare variants "
                         "(and DART mixed at its full pushes)")
    ap.add_argument("--jobs", type=int, default=1, help="DART runs at a time (--fidelity)")
    a = ap.parse_args()
    if a.fidelity:
        fidelity_tables(a.no_dart_scan, a.jobs)
        return
    if a.timing:
        timing_tables(a.no_dart_scan)
        return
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
        print(f"| LIP {mode} | " + " | ".join(lip_cell("push_recovery", mode, x) for x in SCALES) + " |", flush=True)
    if a.no_dart_scan:
        return
    base = load_scenario("push_recovery")
    for label, params, body, controller in VARIANTS if a.variants else VARIANTS[:1]:
        for mode in ("standard", "nonconvex"):
            cells = [dart_cell(base, mode, x, params, body, controller) for x in SCALES]
            print(f"| {label}: {mode} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
