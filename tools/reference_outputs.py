"""The gait generator's outputs on the built-in scenarios, on the ideal LIP, as reference arrays.

Per scenario and mode, every sample's CoM and ZMP references (x, y), the first predicted
footstep (x, y), both feet references (x, y, z) and the QP status / fallback codes. Only APIs the
project has had since a28de81 are used, so that the reference of that commit (before the
step-timing adaptation existed) can be recorded by running this file from its tree:

    PYTHONPATH=<tree> python tools/reference_outputs.py tests/data/main_a28de81_outputs.npz

(``tests/test_timing_identity.py`` recomputes them with the current tree.)
"""

from __future__ import annotations

import sys

import numpy as np

SCENARIOS = ("push_recovery", "obstacle", "mixed")
MODES = ("standard", "nonconvex")
MASS = 40.05  # kg, the DART HRP-4 (the LIP runs use its initial feet and CoM height)
FEET = ((0.007, 0.1016), (0.007, -0.1016))
COM_HEIGHT = 0.724
STATUS = {"optimal": 0, "infeasible": 1, "failed": 2}
FALLBACK = {"none": 0, "sole": 1, "relaxed": 2}


def outputs(name: str, mode: str, params: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(float outputs (n, 12), integer codes (n, 2)) of scenario ``name`` in ``mode`` on the LIP."""
    from cosim.scenario import load_scenario
    from ismpc_core import ISMPC, Obstacle
    from ismpc_core.lip_sim import Kick, simulate_lip

    sc = load_scenario(name).with_mode(mode).with_settings(params)
    p = sc.ismpc_params().replace(com_height=COM_HEIGHT)
    plan = sc.plan(p, *FEET)
    obstacles = [Obstacle(ob.resolved_center(plan), tuple(ob.size[:2])) for ob in sc.obstacles]
    kicks = []
    for pu in sc.pushes:
        dv = (pu.force[0] * p.sampling_time / MASS, pu.force[1] * p.sampling_time / MASS)
        kicks += [Kick(pu.time + i * p.sampling_time, dv) for i in range(int(round(pu.duration / p.sampling_time)))]
    run = simulate_lip(ISMPC(p, plan, mode=sc.mode), sc.duration, kicks, obstacles)
    real = np.array([np.concatenate([o.com_pos_ref[:2], o.zmp_ref, o.footsteps[0] if len(o.footsteps) else (0, 0),
                                     o.lfoot_pos_ref, o.rfoot_pos_ref]) for o in run.outputs])
    codes = np.array([(STATUS[o.status], FALLBACK[o.fallback]) for o in run.outputs], dtype=np.int8)
    return real, codes


def main() -> None:
    arrays = {}
    for n in SCENARIOS:
        for m in MODES:
            real, codes = outputs(n, m)
            arrays[f"{n}/{m}/real"], arrays[f"{n}/{m}/codes"] = real, codes
    np.savez_compressed(sys.argv[1], **arrays)


if __name__ == "__main__":
    main()
