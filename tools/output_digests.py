"""SHA-256 digests of the gait generator's outputs on the built-in scenarios, on the ideal LIP.

A digest covers every sample's references (CoM, ZMP, feet, footsteps), status, fallback, used
sub-region and margin, as exact float64 bytes: two trees give the same digest iff their outputs
are bit-identical. Only APIs that the project has had since a28de81 are used, so that the
reference digests of that commit can be recorded by running this file from its tree:

    PYTHONPATH=<tree> python tools/output_digests.py > tests/data/main_digests.json

(``tests/test_timing_identity.py`` recomputes them with the current tree.)
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import numpy as np

SCENARIOS = ("push_recovery", "obstacle", "mixed")
MODES = ("standard", "nonconvex")
MASS = 40.05  # kg, the DART HRP-4 (the LIP runs use its initial feet and CoM height)
FEET = ((0.007, 0.1016), (0.007, -0.1016))
COM_HEIGHT = 0.724


def digest(name: str, mode: str, params: dict | None = None) -> str:
    """Digest of scenario ``name`` in ``mode`` on the LIP (its pushes as per-sample kicks)."""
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
    h = hashlib.sha256()
    for o in run.outputs:
        for a in (o.com_pos_ref, o.com_vel_ref, o.com_acc_ref, o.zmp_ref, o.zmp_vel_ref, o.lfoot_pos_ref,
                  o.lfoot_vel_ref, o.rfoot_pos_ref, o.rfoot_vel_ref, o.footsteps, o.zmp_box_growth, o.dcm):
            h.update(np.ascontiguousarray(a, dtype=float).tobytes())
        h.update(f"{o.time!r} {o.status} {o.fallback} {o.used_index} {o.selected_index} {o.step_index} "
                 f"{o.phase} {o.support_foot} {o.margin!r}".encode())
    return h.hexdigest()


def main() -> None:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    out = {"commit": commit, "python": sys.version.split()[0], "numpy": np.__version__,
           "digests": {f"{n}/{m}": digest(n, m) for n in SCENARIOS for m in MODES}}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
