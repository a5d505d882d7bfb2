"""Closed-loop LIP demo: a 12-step walk with a lateral push, standard vs non-convex IS-MPC.

``ismpc-lip-demo [--out DIR]`` runs both modes on an ideal LIP, prints a JSON
summary and writes ``DIR/lip_push_demo.png`` (top view with footsteps and the
DCM, plus y of CoM/ZMP against time). The push is placed late in the 4th
step's single support and sized from the closed-form feasibility regions, so
that the DCM leaves F^k(K1) but stays inside F^k(K2): the standard scheme
becomes infeasible, the non-convex one recovers with a crossing step.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .controller import ISMPC
from .lip_sim import Kick, lateral_kick_between_k1_and_k2, simulate_lip
from .params import ISMPCParams
from .plan import FootstepPlan


def run_demo(out_dir: Path) -> dict:
    params = ISMPCParams()
    plan = FootstepPlan.from_walk(params, stride_x=0.2, n_steps=12, first_swing="left")
    t_kick = 4.45
    dv = lateral_kick_between_k1_and_k2(params, plan, t_kick)
    summary: dict = {"push": {"time_s": t_kick, "dv_mps": [round(v, 4) for v in dv]}, "modes": {}}
    runs = {}
    for mode in ("standard", "nonconvex"):
        mpc = ISMPC(params, plan, mode=mode)
        run = simulate_lip(mpc, plan.end_time + 1.0, [Kick(t_kick, dv)])
        runs[mode] = (mpc, run)
        st = run.statuses
        infeasible = [o.time for o in run.outputs if o.status != "optimal"]
        final_gap = float(np.linalg.norm(run.outputs[-1].dcm - run.zmp[-1]))
        ms = 1e3 * np.array([o.solve_time_s for o in run.outputs])
        summary["modes"][mode] = {
            "qp_infeasible_count": len(infeasible),
            "first_infeasible_time": infeasible[0] if infeasible else None,
            "recovered": bool(st.count("optimal") == len(st) and final_gap < 0.01),
            "crossing_steps": sorted({o.step_index for o in run.outputs if o.selected_kind in ("K2", "K3")}),
            "mpc_ms": {"median": round(float(np.median(ms)), 3), "p99": round(float(np.percentile(ms, 99)), 3)},
        }
    out_dir.mkdir(parents=True, exist_ok=True)
    summary["plot"] = str(_plot(runs, plan, params, out_dir / "lip_push_demo.png"))
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _plot(runs: dict, plan: FootstepPlan, params: ISMPCParams, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, axes = plt.subplots(2, 2, figsize=(13, 7))
    for col, (mode, (mpc, run)) in enumerate(runs.items()):
        ax = axes[0, col]
        landed = mpc.state.landed
        for i in range(landed.shape[1]):
            x, y = landed[:, i]
            if abs(x) > 50 or abs(y) > 50:
                continue
            ax.add_patch(Rectangle((x - params.foot_length / 2, y - params.foot_width / 2), params.foot_length,
                                   params.foot_width, fill=False, color="tab:blue" if i % 2 else "tab:red"))
        dcm = np.array([o.dcm for o in run.outputs])
        com = np.array(run.com)
        keep = np.all(np.abs(dcm) < 5, axis=1)
        ax.plot(com[keep, 0], com[keep, 1], "k-", lw=1, label="CoM")
        ax.plot(dcm[keep, 0], dcm[keep, 1], "g--", lw=1, label="DCM")
        ax.set_title(f"{mode}: top view")
        ax.set_aspect("equal")
        ax.set_xlim(-0.3, 3.0)
        ax.set_ylim(-0.6, 0.6)
        ax.legend(loc="upper left")
        ax = axes[1, col]
        t = np.array([o.time for o in run.outputs])
        zmp = np.array(run.zmp)
        centre = np.array([o.zmp_box_centre for o in run.outputs])
        ax.plot(t[keep], com[keep, 1], "k-", label="CoM y")
        ax.plot(t[keep], zmp[keep, 1], "b-", label="ZMP y")
        ax.fill_between(t, centre[:, 1] - params.footprint_y / 2, centre[:, 1] + params.footprint_y / 2,
                        color="tab:blue", alpha=0.15, label="ZMP bounds")
        ax.set_ylim(-0.5, 0.5)
        ax.set_xlabel("t [s]")
        ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/lip_demo", help="output folder (default: out/lip_demo)")
    args = ap.parse_args(argv)
    print(json.dumps(run_demo(Path(args.out)), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
