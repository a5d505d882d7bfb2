"""The fallback QPs keep the ZMP on the sole (controller step 5; paper Sect. III-B, IV-B).

Claim: when the DCM leaves every F^k (no sub-region is feasible, status ``infeasible``), the
fallback QPs may let the ZMP leave the ``d_z`` box, but only as far as the support sole allows:
at every sample the box's growth is at most ``((foot_length - d_z,x) / 2, (foot_width - d_z,y) / 2)``
and the ZMP reference lies in the support polygon (the sole of the stance foot in single support,
the convex hull of both soles in double support). A ZMP off the sole is not realisable by a robot.

The runs are the ideal-LIP versions of the disturbances that make the paper's QP infeasible:
velocity kicks beyond the F^k boundary (at 1.5x, where the sole fallback saturates the growth, and
2x, where the relaxed QP is needed), and the paper's push (Sect. V-A) at the reduced scale of the
DART mechanism tests and at full scale. The bound is computed here from the parameters, not taken
from the controller.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from cosim.scenario import load_scenario
from ismpc_core import ISMPC, FootstepPlan, ISMPCParams
from ismpc_core.controller import MPCOutput
from ismpc_core.lip_sim import Kick, LIPRun, simulate_lip

from test_closed_loop_lip import P as KICK_PARAMS
from test_closed_loop_lip import _kick_scale_at_limit, _walk

MASS = 40.05  # kg, the HRP-4 model (as benchmarks/paper_results.py)
TOL = 1e-9  # m: the QP's box constraints hold to solver precision
KICK_TIME, KICK_DIRECTION = 4.5, (0.3, 1.0)  # as test_closed_loop_lip's kick outside F^k


def _kick_run(fraction: float) -> tuple[ISMPCParams, LIPRun]:
    """A kick of ``fraction`` times the smallest one that leaves F^k(K-bar), mid single support."""
    limit, _ = _kick_scale_at_limit(KICK_TIME, KICK_DIRECTION)
    d = np.asarray(KICK_DIRECTION) / np.linalg.norm(KICK_DIRECTION)
    _, _, run = _walk(kicks=[Kick(KICK_TIME, tuple(fraction * limit * d))])
    return KICK_PARAMS, run


def _push_run(mode: str, scale: float) -> tuple[ISMPCParams, LIPRun]:
    """The paper's push (scenario push_recovery) scaled by ``scale``, as a sequence of per-sample
    velocity kicks F delta / m on the LIP with the plant's CoM height and initial feet."""
    p = ISMPCParams(com_height=0.724)
    plan = FootstepPlan.from_walk(p, 0.2, 0.0, 10, "left", (0.007, 0.1016), (0.007, -0.1016))
    push = load_scenario("push_recovery").pushes[0]
    n = int(round(push.duration / p.sampling_time))
    dv = tuple(np.array(push.force[:2]) * scale * p.sampling_time / MASS)
    kicks = [Kick(push.time + i * p.sampling_time, dv) for i in range(n)]
    return p, simulate_lip(ISMPC(p, plan, mode=mode), plan.end_time + 1.0, kicks)


def _support_polygon_excess(p: ISMPCParams, o: MPCOutput) -> float:
    """Largest signed distance of the ZMP reference outside the support polygon [m] (< 0 inside):
    the convex hull of the soles of the feet on the ground (reference height 0), yaw 0."""
    half = 0.5 * np.array([p.foot_length, p.foot_width])
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    feet = [f[:2] for f in (o.lfoot_pos_ref, o.rfoot_pos_ref) if f[2] <= 1e-12]
    assert feet, f"no foot on the ground at t = {o.time:.2f} s"
    corners = np.vstack([c + signs * half for c in feet])
    if len(feet) == 1:
        return float(np.max(np.abs(o.zmp_ref - feet[0]) - half))
    hull = ConvexHull(corners)
    return float(np.max(hull.equations[:, :2] @ o.zmp_ref + hull.equations[:, 2]))  # unit normals


RUNS = {
    "kick 1.5x outside F^k": lambda: _kick_run(1.5),
    "kick 2x outside F^k": lambda: _kick_run(2.0),
    "reduced push, standard": lambda: _push_run("standard", 0.78),
    "full push, standard": lambda: _push_run("standard", 1.0),
    "full push, nonconvex": lambda: _push_run("nonconvex", 1.0),
}


@pytest.mark.parametrize("name", list(RUNS))
def test_fallback_zmp_stays_on_the_support_sole(name):
    p, run = RUNS[name]()
    room = np.array([0.5 * (p.foot_length - p.footprint_x), 0.5 * (p.foot_width - p.footprint_y)])
    assert any(o.status == "infeasible" for o in run.outputs), "the run never needed a fallback"
    growth = np.array([o.zmp_box_growth for o in run.outputs])
    worst = growth.max(axis=0)
    assert np.all(growth >= 0.0)
    assert np.all(worst <= room + TOL), f"ZMP box grown by {worst} m, the sole allows {room} m"
    for o in run.outputs:
        if o.fallback == "none":
            assert np.all(o.zmp_box_growth == 0.0), o.time  # no growth without a fallback
        excess = _support_polygon_excess(p, o)
        assert excess <= TOL, f"t = {o.time:.2f} s ({o.fallback}): ZMP {excess:.2e} m off the support sole(s)"
    if name.startswith("kick"):
        # 1.5x: the sole QP's growth saturates at the room; 2x: the relaxed QP uses the whole room.
        # Either way the bound is reached: the checks above are made at it, not far from it.
        assert np.any(np.abs(growth - room) < 1e-12)
