"""What crossing swing a push asks for, against what the DART HRP-4's stance sole can react (issue #12).

A measurement tool, not part of the test run. Two parts:

1. **The swing the plan needs** (ideal LIP, fast). ``push_recovery`` with the joint choice
   (nonconvex + step timing) at each push scale, for each swing limit (``swing_max_accel``
   [m/s^2], 0 = the paper's unlimited quintic; ``swing_max_speed`` [m/s]), with the tangent
   crossing route the DART master uses. Per run: the fallback samples, the shortest adapted
   single support [s], and the crossing step's peak horizontal reference acceleration per axis
   [m/s^2] (finite differences of the swing foot's reference velocity, 10 ms samples).
2. **What the sole can react** (``--dart``, two 4 s DART walks, ~10 s). In DART the stance CoP
   departs from the LIP CoP of the measured CoM, c - z_c / g * c'', in proportion to the swing
   reference's horizontal acceleration (the swing leg's reaction, which the LIP leaves out). The
   slope [m per m/s^2] is the least-squares fit over the single supports of a walk along each
   axis. The CoP shift a crossing step asks for is then slope x peak acceleration, to hold
   against the sole's half length and half width (from its centre), where the LIP's own ZMP
   needs part of that room too.

    python tools/swing_budget.py [--scales 0.87,0.9,1.0] [--accels 16,24,40,0] [--speeds 1.5,2.5] [--dart]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.lip_run import run_scenario_lip  # noqa: E402
from cosim.scenario import load_scenario  # noqa: E402
from tools.swing_cop import swing_reference_accel  # noqa: E402

GRAVITY = 9.81  # [m/s^2]
#: the DART master's crossing route (cosim.master.DART_CROSSING_SWING), set here for the LIP runs
ROUTE = "tangent"
#: per-step lateral displacement of the sideways walk that fits the y slope [m]
SIDEWAYS_STRIDE = 0.1


def crossing_peak_accel(outputs: list, dt: float) -> tuple[float, float] | None:
    """Peak |swing reference acceleration| (x, y) [m/s^2] over the single supports whose step
    lands in a crossing sub-region (K2/K3); None if there is none."""
    peaks = np.zeros(2)
    found = False
    prev = None
    for o in outputs:
        crossing = (o.phase == "single" and o.used_index is not None and o.support_regions
                    and o.support_regions[o.used_index].kind in ("K2", "K3"))
        v = (o.rfoot_vel_ref if o.support_foot == "left" else o.lfoot_vel_ref)[:2]
        if crossing and prev is not None and prev[0] == (o.step_index, o.support_foot):
            peaks = np.maximum(peaks, np.abs((v - prev[1]) / dt))
            found = True
        prev = ((o.step_index, o.support_foot), np.asarray(v, dtype=float)) if o.phase == "single" else None
    return (float(peaks[0]), float(peaks[1])) if found else None


def lip_rows(scales: list[float], accels: list[float], speeds: list[float]) -> list[dict]:
    base = load_scenario("push_recovery")
    rows = []
    for scale in scales:
        sc = base.with_pushes_scaled(scale)
        for speed in speeds:
            for accel in accels:
                params = {"timing_adaptation": True, "crossing_swing": ROUTE, "swing_max_accel": accel,
                          "swing_max_speed": speed}
                r = run_scenario_lip(sc, mode="nonconvex", params=params)
                ss = r.adapted_single_supports
                peak = crossing_peak_accel(r.run.outputs, r.mpc.params.sampling_time)
                rows.append({"scale": scale, "swing_max_speed": speed, "swing_max_accel": accel,
                             "fallback_samples": r.infeasible_samples, "standing": r.standing,
                             "crossing": r.crossing, "shortest_single_support_s": min(ss.values()) if ss else None,
                             "crossing_peak_accel_xy": peak})
                print(json.dumps(rows[-1]), flush=True)
    return rows


def dart_slope() -> dict:
    """Fit the stance CoP's departure from the LIP CoP on the swing reference's acceleration, per
    axis on a DART walk along it (x: push_recovery's walk before its push; y: the same walk
    sideways, ``SIDEWAYS_STRIDE`` per step), over the single supports after the first 0.5 s."""
    from cosim.master import run_cosim  # DART only here: part 1 runs without it

    base = load_scenario("push_recovery")
    until = min(p.time for p in base.pushes)
    base = dataclasses.replace(base.with_pushes_scaled(0.0), duration=until)
    walks = {"x": base, "y": dataclasses.replace(base, stride_x=0.0, stride_y=SIDEWAYS_STRIDE)}
    out = {}
    for ax, sc in walks.items():
        L = run_cosim(sc).log
        t = L.array("t")
        dt = float(np.median(np.diff(t)))
        single = (L.array("phase") == 1) & (t > 0.5)
        com_acc = np.convolve(np.gradient(L.array(f"com_v{ax}"), dt), np.ones(3) / 3, mode="same")
        lip_cop = L.array(f"com_{ax}") - L.array("com_z") / GRAVITY * com_acc
        shift = L.array(f"zmp_{ax}") - lip_cop
        swing_acc = swing_reference_accel(L.array, dt)[ax]
        m = single & np.isfinite(shift) & np.isfinite(swing_acc)
        slope, _ = np.polyfit(swing_acc[m], shift[m], 1)
        out[ax] = {"slope_m_per_mps2": float(slope), "corr": float(np.corrcoef(swing_acc[m], shift[m])[0, 1]),
                   "walk_peak_accel": float(np.abs(swing_acc[m]).max())}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scales", default="0.87,0.9,1.0", help="push scales (comma-separated)")
    ap.add_argument("--accels", default="16,24,40,0", help="swing_max_accel values [m/s^2] (0 = unlimited)")
    ap.add_argument("--speeds", default="1.5,2.5", help="swing_max_speed values [m/s]")
    ap.add_argument("--dart", action="store_true", help="also fit the CoP shift per m/s^2 on a DART plain walk")
    a = ap.parse_args(argv)

    def floats(s: str) -> list[float]:
        return [float(v) for v in s.split(",") if v.strip()]

    rows = lip_rows(floats(a.scales), floats(a.accels), floats(a.speeds))
    if a.dart:
        fit = dart_slope()
        p = load_scenario("push_recovery").ismpc_params()
        half = {"x": p.foot_length / 2.0, "y": p.foot_width / 2.0}
        print(json.dumps({"dart_fit": fit, "sole_half_extent_m": half}))
        for r in rows:
            if r["crossing_peak_accel_xy"] is not None:
                need = {ax: fit[ax]["slope_m_per_mps2"] * r["crossing_peak_accel_xy"][i] for i, ax in enumerate("xy")}
                print(json.dumps({"scale": r["scale"], "swing_max_speed": r["swing_max_speed"],
                                  "swing_max_accel": r["swing_max_accel"],
                                  "cop_shift_needed_m": {ax: round(v, 4) for ax, v in need.items()},
                                  "over_sole_half_extent": {ax: round(need[ax] / half[ax], 2) for ax in need}}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
