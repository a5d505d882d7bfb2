"""Cost of one control period of the DART HRP-4 plant (WBC + DART steps).

Runs a 10 s closed-loop walk on IS-MPC references (``ismpc_core``; the MPC time
is not counted), or 10 s of standing if ``ismpc_core`` is not importable, and
prints JSON with the median / p90 / p99 of ``HRP4Plant.step`` [ms], the part
spent in the whole-body controller (all its calls in a period: one for the
velocity controller, one QP per ``IDGains.qp_every`` DART steps for the torque
controller), and the real-time factor of the plant alone.
Goal: median <= 1 ms.

    .venv/bin/python benchmarks/bench_plant.py [--seconds 10] [--standing]
        [--controller velocity|torque] [--internal-dt 0.005] [--qp-every 1]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.id_wbc import IDGains  # noqa: E402
from cosim.plant import CONTROLLERS, HRP4Plant, PlantConfig, TaskReferences  # noqa: E402


class _Timed:
    """Wraps a callable and records the duration of each call [s]."""

    def __init__(self, fn):
        self.fn = fn
        self.times: list[float] = []

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        out = self.fn(*args, **kwargs)
        self.times.append(time.perf_counter() - t0)
        return out


def _stats(seconds: list[float]) -> dict[str, float]:
    t = 1e3 * np.asarray(seconds)
    return {
        "median_ms": round(float(np.median(t)), 4),
        "p90_ms": round(float(np.percentile(t, 90)), 4),
        "p99_ms": round(float(np.percentile(t, 99)), 4),
    }


def run(
    seconds: float, standing: bool, controller: str = "torque", internal_dt: float | None = None, qp_every: int = 1
) -> dict:
    plant = HRP4Plant(PlantConfig(controller=controller, internal_dt=internal_dt, id_gains=IDGains(qp_every=qp_every)))
    ctrl = plant.controller.whole_body
    wbc_timer = _Timed(ctrl.compute)
    ctrl.compute = wbc_timer  # instance attribute: this plant only
    m = plant.measure()
    mpc = None
    if not standing:
        try:
            from ismpc_core import ISMPC, FootstepPlan, ISMPCParams
        except ImportError:
            standing = True
        else:
            params = ISMPCParams(com_height=float(m.com_pos[2]))
            plan = FootstepPlan.from_walk(
                params, stride_x=0.2, n_steps=12, first_swing="right",
                left_foot=tuple(m.lfoot_pos[:2]), right_foot=tuple(m.rfoot_pos[:2]),
            )  # fmt: skip
            mpc = ISMPC(params, plan)
    hold = TaskReferences.standing(m)
    n = int(round(seconds / plant.config.control_period))
    step_times = []
    wbc_times = []  # controller time per period
    for _ in range(n):
        refs = TaskReferences.from_mpc_output(mpc.step(m.com_pos, m.com_vel, None)) if mpc else hold
        calls = len(wbc_timer.times)
        t0 = time.perf_counter()
        m = plant.step(refs)
        step_times.append(time.perf_counter() - t0)
        wbc_times.append(sum(wbc_timer.times[calls:]))
        if plant.fallen:
            break
    total = float(np.sum(step_times))
    return {
        "scenario": "standing" if mpc is None else "walk (IS-MPC, stride 0.2 m, measured CoM)",
        "controller": controller,
        "simulated_s": round(m.time, 3),
        "fallen": plant.fallen,
        "internal_dt": plant.config.internal_dt,
        "dart_steps_per_period": plant.config.steps_per_period,
        "controller_calls_per_period": round(len(wbc_timer.times) / max(len(step_times), 1), 3),
        "step": _stats(step_times),
        "wbc": _stats(wbc_times),
        "rest_median_ms": round(1e3 * float(np.median(np.subtract(step_times, wbc_times))), 4),
        "plant_real_time_factor": round(m.time / total, 2),
        "goal_median_ms": 1.0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated time [s]")
    ap.add_argument("--standing", action="store_true", help="stand instead of walking")
    ap.add_argument("--controller", choices=CONTROLLERS, default="torque", help="whole-body controller")
    ap.add_argument("--internal-dt", type=float, default=None, help="DART step [s] (default: the controller's)")
    ap.add_argument("--qp-every", type=int, default=1, help="torque controller: DART steps per QP")
    args = ap.parse_args()
    print(json.dumps(run(args.seconds, args.standing, args.controller, args.internal_dt, args.qp_every), indent=2))


if __name__ == "__main__":
    main()
