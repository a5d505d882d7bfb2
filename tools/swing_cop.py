"""Per single support of a co-simulation log: the swing reference's peak horizontal acceleration and
the share of the single support the measured stance CoP spends at the sole's edge (issue #17).

    python tools/swing_cop.py LOG.csv [--edge 0.005] [--foot-length 0.25] [--foot-width 0.13]

A measurement tool, not part of the test run. The swing reference's acceleration is the finite
difference of the logged foot reference velocity (the FMU's ``{l,r}foot_ref_v{x,y}``) over the log's
sample time, i.e. the mean acceleration of each sample; the stance sole is the box ``foot_length x
foot_width`` centred on the measured stance foot (the plant measures the feet at the sole centres),
turned by the stance foot's reference yaw; "at the edge" = within ``--edge`` [m] of its boundary
along either of its axes. One JSON line per single support: step index, start / end [s], peak
|acc| x / y [m/s^2] and the share at the edge.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from collections.abc import Callable

import numpy as np


def load(path: str) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{path}: no rows")
    num = lambda x: float(x) if x not in ("", "None") else math.nan  # noqa: E731
    return {k: np.array([num(r[k]) for r in rows]) for k in rows[0]}


def swing_reference_accel(column: Callable[[str], np.ndarray], dt: float) -> dict[str, np.ndarray]:
    """Per axis ("x", "y"), the swing foot reference's acceleration [m/s^2] of each sample: the
    finite difference of the logged reference velocity of the foot that is not the support foot
    (``column(name)`` gives a log column, ``dt`` [s] the sample time)."""
    left_stance = column("support_foot") == 1  # Foot.left = 1: the right foot swings
    return {a: np.where(left_stance, np.gradient(column(f"rfoot_ref_v{a}"), dt),
                        np.gradient(column(f"lfoot_ref_v{a}"), dt)) for a in "xy"}


def single_supports(D: dict[str, np.ndarray], foot_length: float, foot_width: float, edge: float) -> list[dict]:
    t = D["t"]
    dt = float(np.median(np.diff(t)))
    left_stance = D["support_foot"] == 1  # Foot.left = 1: the right foot swings
    acc = swing_reference_accel(D.__getitem__, dt)
    out = []
    ss = D["phase"] == 1
    idx = np.where(ss)[0]
    if len(idx) == 0:
        return out
    groups = np.split(idx, np.where(np.diff(idx) > 1)[0] + 1)
    for g in groups:
        left = left_stance[g]
        fx = np.where(left, D["lfoot_x"][g], D["rfoot_x"][g])
        fy = np.where(left, D["lfoot_y"][g], D["rfoot_y"][g])
        yaw = np.where(left, D["lfoot_ref_yaw"][g], D["rfoot_ref_yaw"][g])
        dx, dy = D["zmp_x"][g] - fx, D["zmp_y"][g] - fy
        c, s = np.cos(yaw), np.sin(yaw)
        u, w = c * dx + s * dy, -s * dx + c * dy  # CoP in the sole's frame
        at_edge = (np.abs(u) >= 0.5 * foot_length - edge) | (np.abs(w) >= 0.5 * foot_width - edge)
        out.append({
            "step": int(D["step_index"][g[0]]), "t0": round(float(t[g[0]]), 3), "t1": round(float(t[g[-1]]), 3),
            "peak_acc_x": round(float(np.nanmax(np.abs(acc["x"][g]))), 2),
            "peak_acc_y": round(float(np.nanmax(np.abs(acc["y"][g]))), 2),
            "cop_at_edge_share": round(float(np.mean(at_edge)), 3),
        })
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("log")
    ap.add_argument("--edge", type=float, default=0.005, help="distance to the sole's edge counted as at it [m]")
    ap.add_argument("--foot-length", type=float, default=0.25, help="sole length [m]")
    ap.add_argument("--foot-width", type=float, default=0.13, help="sole width [m]")
    a = ap.parse_args(argv)
    for row in single_supports(load(a.log), a.foot_length, a.foot_width, a.edge):
        print(json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
