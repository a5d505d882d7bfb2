"""FMU overhead: time per MPC iteration through fmpy vs ``ISMPC.step`` in process.

``python benchmarks/bench_fmu.py [--fmu PATH] [--repeat N]`` runs the default
12-step walk in closed loop with an ideal LIP (exact discretisation, as
``ismpc_core.lip_sim.simulate_lip``) N times each way, interleaved, and prints
JSON: per-iteration times (median over the repeats of the mean over the walk) of

* ``library_step``: ``ISMPC.step`` called directly;
* ``fmu_do_step``: ``fmi2DoStep`` through fmpy (the same MPC iteration plus the
  FMI/pythonfmu call, the slave's input checks and output mapping), with a
  host that reads only the ZMP velocity the LIP needs;
* ``fmu_mpc_inside``: the MPC time measured inside the FMU (``solve_time``), so
  ``slave_wrapper_us`` = do_step - mpc_inside is the slave's own cost;
* ``fmu_exchange_all_outputs``: ``fmi2SetReal`` of the 8 measured inputs +
  ``fmi2DoStep`` + ``fmi2GetReal``/``fmi2GetInteger`` of every output (what a host
  that logs everything pays per communication step);

and the overheads in percent of ``library_step`` (goal: do_step <= 10 %).
Without ``--fmu`` the FMU is built into a temporary folder first.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams  # noqa: E402
from ismpc_core.lip import discrete_lip  # noqa: E402

P = ISMPCParams()
PLAN = FootstepPlan.from_walk(P, 0.2, 0.0, 12, "right", (0.0, 0.1), (0.0, -0.1))
N = int(round((PLAN.end_time + 1.0) / P.sampling_time))
STATE_INPUTS = ("com_x", "com_y", "com_z", "com_vx", "com_vy", "com_vz", "zmp_x", "zmp_y")


def library_walk() -> float:
    """Mean seconds per ISMPC.step over the walk (closed loop, ideal LIP)."""
    A, B = discrete_lip(P.eta, P.sampling_time)
    mpc = ISMPC(P, PLAN, mode="nonconvex")
    x, y = np.zeros(3), np.zeros(3)
    spent = 0.0
    for _ in range(N):
        com, vel, zmp = [x[0], y[0], P.com_height], [x[1], y[1], 0.0], [x[2], y[2]]
        t0 = time.perf_counter()
        out = mpc.step(com, vel, zmp, ())
        spent += time.perf_counter() - t0
        x = A @ x + B * out.zmp_vel_ref[0]
        y = A @ y + B * out.zmp_vel_ref[1]
    return spent / N


class FMUWalk:
    def __init__(self, fmu_path: Path) -> None:
        from fmpy import extract, read_model_description

        self.md = read_model_description(str(fmu_path))
        self.unzipdir = extract(str(fmu_path))
        v = {x.name: x for x in self.md.modelVariables}
        self.vr_in = [v[n].valueReference for n in STATE_INPUTS]
        self.vr_real = [x.valueReference for x in self.md.modelVariables if x.causality == "output" and x.type == "Real"]
        self.vr_int = [x.valueReference for x in self.md.modelVariables if x.causality == "output" and x.type == "Integer"]
        self.vr_lip = [v[n].valueReference for n in ("zmp_ref_vx", "zmp_ref_vy", "solve_time")]

    def run(self, read_all: bool) -> dict[str, float]:
        """Mean seconds per iteration: doStep alone, the whole exchange, the MPC inside the FMU.

        ``read_all``: the host reads every output after each step (else only the
        ZMP velocity the LIP needs and ``solve_time``).
        """
        from fmpy.fmi2 import FMU2Slave

        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="bench")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        A, B = discrete_lip(P.eta, P.sampling_time)
        x, y = np.zeros(3), np.zeros(3)
        step = total = inner = 0.0
        h = P.sampling_time
        for k in range(N):
            u = [x[0], y[0], P.com_height, x[1], y[1], 0.0, x[2], y[2]]
            t0 = time.perf_counter()
            fmu.setReal(self.vr_in, u)
            t1 = time.perf_counter()
            fmu.doStep(k * h, h)
            t2 = time.perf_counter()
            if read_all:
                fmu.getReal(self.vr_real)
                fmu.getInteger(self.vr_int)
            zvx, zvy, solve = fmu.getReal(self.vr_lip)
            t3 = time.perf_counter()
            step += t2 - t1
            total += t3 - t0
            inner += solve
            x = A @ x + B * zvx
            y = A @ y + B * zvy
        fmu.terminate()
        fmu.freeInstance()
        return {"do_step": step / N, "exchange": total / N, "mpc_inside": inner / N}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", type=Path, default=None, help="FMU to time (default: build one)")
    ap.add_argument("--repeat", type=int, default=5, help="walks per variant (default 5)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        fmu_path = args.fmu
        if fmu_path is None:
            sys.path.insert(0, str(ROOT))
            import build_fmu

            fmu_path = build_fmu.build(Path(tmp))
        walk = FMUWalk(fmu_path)
        lib, lean, full = [], [], []
        library_walk()  # warm-up (imports, caches)
        walk.run(False)
        for _ in range(args.repeat):  # interleaved, so that machine load hits all variants alike
            lib.append(library_walk())
            lean.append(walk.run(False))
            full.append(walk.run(True))
    med = statistics.median
    t_lib = med(lib)
    t = {
        "library_step": t_lib,
        "fmu_do_step": med(r["do_step"] for r in lean),
        "fmu_mpc_inside": med(r["mpc_inside"] for r in lean),
        "fmu_exchange_all_outputs": med(r["exchange"] for r in full),
    }
    result = {
        "walk": {"steps": 12, "iterations": N, "mode": "nonconvex", "repeats": args.repeat},
        "per_iteration_us": {k: round(v * 1e6, 1) for k, v in t.items()},
        "overhead_percent": {
            "do_step": round(100 * (t["fmu_do_step"] / t_lib - 1), 1),
            "exchange_all_outputs": round(100 * (t["fmu_exchange_all_outputs"] / t_lib - 1), 1),
        },
        "slave_wrapper_us": round((t["fmu_do_step"] - t["fmu_mpc_inside"]) * 1e6, 1),
        "goal_percent": 10.0,
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
    result["meets_goal"] = result["overhead_percent"]["do_step"] <= result["goal_percent"]
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
