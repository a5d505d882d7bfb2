"""summary.json of a co-simulation run, and the reconstruction of the gait generator's view.

The FMU reports the selected sub-region and its F^k; for plots the whole
decomposition and every F^k(K_nu) are rebuilt at chosen instants with the same
library the FMU carries (``ismpc_core``), from the logged measurements and the
footsteps that had landed by then (:func:`mpc_view`).

``min_obstacle_clearance`` is the smallest horizontal distance [m] between a
sole rectangle (``foot_length x foot_width`` around the measured sole
position) and an obstacle rectangle, over the samples where that foot is low
(sole below the obstacle top + 1 cm); negative when they overlap.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fmu_src.nonconvex_ismpc_fmu_ports import FallbackQP, QPStatus, RegionKind
from ismpc_core import ISMPC, Obstacle
from ismpc_core.controller import Iteration
from ismpc_core.zmp_constraint import centre_rows

from .master import CosimRun

LOW_FOOT_MARGIN = 0.01  # m


def _rect_distance(c1, s1, c2, s2) -> float:
    """Horizontal distance of two axis-aligned rectangles (centre, size); negative = overlap depth."""
    gx = abs(c1[0] - c2[0]) - (s1[0] + s2[0]) / 2
    gy = abs(c1[1] - c2[1]) - (s1[1] + s2[1]) / 2
    if gx < 0 and gy < 0:
        return max(gx, gy)
    return math.hypot(max(gx, 0.0), max(gy, 0.0))


def min_obstacle_clearance(run: CosimRun) -> float | None:
    if not run.obstacles:
        return None
    p, log = run.params, run.log
    sole = (p.foot_length, p.foot_width)
    best = math.inf
    upright = log.array("t") < (run.fall_time if run.fall_time is not None else math.inf)  # a fallen robot lies anywhere
    for f in ("l", "r"):
        x, y, z = log.array(f"{f}foot_x"), log.array(f"{f}foot_y"), log.array(f"{f}foot_z")
        for (cx, cy), (sx, sy, sz) in run.obstacles:
            low = (z <= sz + LOW_FOOT_MARGIN) & upright
            for xi, yi in zip(x[low], y[low]):
                best = min(best, _rect_distance((xi, yi), sole, (cx, cy), (sx, sy)))
    return None if math.isinf(best) else float(best)


def clock_shifts(run: CosimRun) -> np.ndarray:
    """How far the FMU's plan clock ran ahead of real time at the start of each sample [s]: the
    touch-downs brought forward by the step-timing adaptation (0 without it), read off the
    previous sample's ``touchdown_time`` against the plan."""
    log, plan = run.log, run.plan
    n = len(log)
    shift = np.zeros(n)
    if not plan.n_steps or n < 2:
        return shift
    ends = np.array([s.t_end for s in plan.steps])
    idx = np.clip(log.array("step_index").astype(int), 1, plan.n_steps) - 1
    shift[1:] = ends[idx[:-1]] - log.array("touchdown_time")[:-1]
    return np.maximum(shift, 0.0)


def timing_adaptations(run: CosimRun) -> dict[str, Any]:
    """Steps whose single support the timing adaptation shortened, and the largest shortening [s]."""
    if not len(run.log):
        return {"count": 0, "max_shortening_s": 0.0}
    shift = clock_shifts(run)
    step = run.log.array("step_index").astype(int)
    per_step = {}
    for i in range(1, len(shift)):
        d = shift[i] - shift[i - 1]
        if d > 1e-12:
            per_step[int(step[i - 1])] = per_step.get(int(step[i - 1]), 0.0) + float(d)
    return {"count": len(per_step), "max_shortening_s": max(per_step.values(), default=0.0)}


def swing_peaks(run: CosimRun) -> dict[str, float]:
    """Peak horizontal speed [m/s] and acceleration [m/s^2] of the feet references (the swing's)."""
    log, h = run.log, run.params.sampling_time
    if len(log) < 2:
        return {"speed": 0.0, "acceleration": 0.0}
    speed = acc = 0.0
    for f in ("l", "r"):
        v = np.column_stack([log.array(f"{f}foot_ref_vx"), log.array(f"{f}foot_ref_vy")])
        speed = max(speed, float(np.max(np.hypot(v[:, 0], v[:, 1]))))
        a = np.diff(v, axis=0) / h
        acc = max(acc, float(np.max(np.hypot(a[:, 0], a[:, 1]))))
    return {"speed": speed, "acceleration": acc}


def plant_fidelity(run: CosimRun) -> dict[str, Any]:
    """How closely the plant followed the gait generator's LIP, per single support (issue #17).

    For every single support (a maximal run of samples with ``phase`` = 1, up to a fall) the sum,
    over its samples, of the horizontal norm of ``dcm_err`` (log.csv: the plant's DCM at the end
    of the sample against the generator's one-sample LIP prediction, see
    ``cosim.master.dcm_prediction_error``) [m]: the DCM drift the LIP did not see in that single
    support, counted without cancellation. Samples during which a push acts are left out: the
    push is an external force, not a plant-model mismatch, and its jump (impulse / (m eta)) would
    swamp the plant's share. ``max_m`` is the largest per-single-support sum of the run [m],
    ``total_m`` their sum, ``max_sample_m`` the largest single sample's norm [m].
    """
    log, h = run.log, run.params.sampling_time
    empty = {"per_single_support": [], "max_m": 0.0, "total_m": 0.0, "max_sample_m": 0.0}
    if not len(log):
        return empty
    t = log.array("t")
    err = np.hypot(log.array("dcm_err_x"), log.array("dcm_err_y"))
    keep = log.array("phase") == 1
    if run.fall_time is not None:
        keep &= t < run.fall_time - 1e-9
    for p in run.scenario.pushes:
        if any(f != 0.0 for f in p.force):
            keep &= ~((t < p.time + p.duration - 1e-9) & (t + h > p.time + 1e-9))
    single = log.array("phase") == 1
    step = log.array("step_index").astype(int)
    supports: list[dict[str, Any]] = []
    i, n = 0, len(t)
    while i < n:
        if not single[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and single[j + 1] and step[j + 1] == step[i]:
            j += 1
        sel = keep[i : j + 1]
        if sel.any():
            supports.append({"step": int(step[i]), "t_start": round(float(t[i]), 3),
                             "t_end": round(float(t[j] + h), 3), "samples": int(sel.sum()),
                             "sum_abs_dcm_err_m": float(err[i : j + 1][sel].sum())})
        i = j + 1
    if not supports:
        return empty
    sums = [s["sum_abs_dcm_err_m"] for s in supports]
    return {"per_single_support": supports, "max_m": max(sums), "total_m": float(sum(sums)),
            "max_sample_m": float(err[keep].max())}


def variant_label(mode: str, params: dict[str, Any]) -> str:
    """"standard", "nonconvex", or either with "+timing" (the step-timing adaptation on)."""
    return mode + ("+timing" if params.get("timing_adaptation") else "")


def summarize(run: CosimRun) -> dict[str, Any]:
    log = run.log
    t = log.array("t")
    status = log.array("qp_status")
    bad = np.flatnonzero(status != QPStatus.optimal)
    ms = 1e3 * log.array("solve_time")
    sim_s = float(len(t) * run.params.sampling_time)
    n = max(len(t), 1)
    kinds = [RegionKind(f.region_kind).name for f in run.footsteps]
    return {
        "scenario": run.scenario.name,
        "mode": run.mode,
        "variant": variant_label(run.mode, run.scenario.params),
        "controller": run.extra.get("controller", "velocity"),
        "completed": bool(run.completed),
        "fell": bool(run.fell),
        "fall_time": run.fall_time,
        "qp_infeasible_count": int(len(bad)),
        "first_infeasible_time": float(t[bad[0]]) if len(bad) else None,
        "fallback_samples": {qp.name: int(np.sum(log.array("fallback_qp") == qp))
                             for qp in FallbackQP if qp != FallbackQP.none},
        "max_zmp_box_growth": [float(np.max(log.array(f"zmp_box_growth_{a}"), initial=0.0)) for a in "xy"],
        "steps_taken": len(run.footsteps),
        "footsteps": [
            {"t": round(f.t, 3), "x": round(f.x, 4), "y": round(f.y, 4), "foot": f.foot, "region_kind": k,
             "qp": FallbackQP(f.fallback_qp).name, "measured_x": round(f.measured[0], 4),
             "measured_y": round(f.measured[1], 4), "timing_adapted": f.adapted}
            for f, k in zip(run.footsteps, kinds)
        ],
        "crossing_steps": sum(k in ("K2", "K3") for k in kinds),
        "timing_adaptations": timing_adaptations(run),
        "swing_reference_peak": swing_peaks(run),
        "plant_fidelity": plant_fidelity(run),
        "obstacle_contacts": sum(e.kind == "obstacle_contact" for e in run.events),
        "sole_sole_contacts": sum(e.kind == "sole_sole_contact" for e in run.events),
        "min_obstacle_clearance": min_obstacle_clearance(run),
        "joint_limit_violation": dict(zip(("max_rad", "dof", "time"),
                                          run.extra.get("joint_limit_violation", (0.0, "", None)))),
        "pushes": [{"time": p.time, "force": list(p.force), "duration": p.duration, "body": p.body}
                   for p in run.scenario.pushes],
        "obstacles": [{"center": list(c), "size": list(s)} for c, s in run.obstacles],
        "mpc_ms": {"median": float(np.median(ms)) if len(ms) else None,
                   "p99": float(np.percentile(ms, 99)) if len(ms) else None},
        "fmu_step_ms": 1e3 * run.fmu_s / n,
        "plant_step_ms": 1e3 * run.plant_s / n,
        "simulated_s": sim_s,
        "real_time_factor": sim_s / run.wall_s if run.wall_s > 0 else None,
        "wall_s": run.wall_s,
        "setup_s": run.setup_s,
        "fmu": str(run.fmu_path),
    }


# -- the gait generator's view, rebuilt -------------------------------------------------
def landed_vector(run: CosimRun, k: int) -> np.ndarray:
    """The footstep vectors (2, n_p) the FMU held at sample ``k``: candidates, landed ones replaced."""
    plan = run.plan
    landed = np.vstack([plan.candidate_vector(0), plan.candidate_vector(1)])
    t_k = k * run.params.sampling_time
    for n, f in enumerate(run.footsteps):
        if f.t <= t_k + 1e-9 and n < plan.n_steps:
            landed[:, 2 + n] = (f.x, f.y)
    return landed


def mpc_view(run: CosimRun, k: int, mpc: ISMPC | None = None) -> Iteration:
    """Decomposition, F^k of every sub-region and the selection at sample ``k``.

    ``mpc``: an ISMPC of this run's params, plan and mode to reuse (``replay_at`` resets its
    state); building one costs about 35 ms (the QP builder), which matters per frame."""
    if mpc is None:
        mpc = ISMPC(run.params, run.plan, mode=run.mode)
    c = run.log.columns
    shift, adapted, feet, feet_vel = 0.0, -1, None, None
    if k > 0 and run.params.timing_adaptation:  # the plan's clock as the FMU had it (its swing clock
        shift = float(clock_shifts(run)[k])  # is not logged: the reach cut uses the plan's)
        if c["timing_adapted"][k - 1] == 1:
            adapted = int(c["step_index"][k - 1]) - 1
    if k > 0:  # the generator's feet references at t_k are its outputs of the previous sample
        feet = {side: [c[f"{f}foot_ref_{a}"][k - 1] for a in "xyz"] for f, side in (("l", "left"), ("r", "right"))}
        feet_vel = {side: [c[f"{f}foot_ref_v{a}"][k - 1] for a in "xyz"] for f, side in (("l", "left"), ("r", "right"))}
    mpc.replay_at(k, landed_vector(run, k), feet, clock_shift=shift, adapted_step=adapted, feet_vel=feet_vel)
    com = [c["com_x"][k], c["com_y"][k], c["com_z"][k]]
    vel = [c["com_vx"][k], c["com_vy"][k], 0.0]
    if run.extra.get("zmp_feedback", "reference") == "reference" and k > 0:
        zmp = [c["zmp_ref_x"][k - 1], c["zmp_ref_y"][k - 1]]  # what the master fed to the FMU
    else:
        zmp = [c["zmp_x"][k], c["zmp_y"][k]]
    obstacles = [Obstacle(center=c, size=s[:2]) for c, s in run.obstacles] if run.mode == "nonconvex" else []
    return mpc.prepare(com, vel, zmp, obstacles)


def zmp_box_centres(run: CosimRun) -> np.ndarray:
    """(n, 2) centre of the moving ZMP box at every logged sample, with the landed footsteps [m]."""
    plan = run.plan
    t = run.log.array("t") + clock_shifts(run)
    M = centre_rows(plan.anchor_weights, plan.ramp_starts, plan.ramp_durations, t)
    landed = landed_vector(run, len(t))
    return np.column_stack([M @ landed[0], M @ landed[1]])
