"""A scenario on the ideal LIP: the gait generator alone, no physics (the MPC's own model as plant).

The LIP is the one the MPC assumes (:func:`ismpc_core.lip_sim.simulate_lip`): the references of a
sample are the next measurement. A push of force ``F`` [N] for ``T`` seconds becomes a CoM
velocity change ``F delta / m`` at each of its ``T / delta`` samples (``m`` the HRP-4's mass).
The initial feet and CoM height are the DART HRP-4's, so that a LIP run and a DART run of the
same scenario share the plan. Recovered, in the paper's sense: after the first push every QP was
optimal (no fallback sample), and at the end the robot stands (DCM on the ZMP).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ismpc_core import ISMPC, Obstacle
from ismpc_core.lip_sim import Kick, LIPRun, simulate_lip

from .scenario import Scenario

#: the DART HRP-4 model's mass [kg], initial feet [m] and CoM height [m] (cosim.plant measures them)
HRP4_MASS = 40.05
HRP4_LEFT_FOOT = (0.007, 0.1016)
HRP4_RIGHT_FOOT = (0.007, -0.1016)
HRP4_COM_HEIGHT = 0.724
#: the DCM is this close to the ZMP at the end of a run that stands [m]
STANDING_TOLERANCE = 0.05


@dataclass
class LIPScenarioRun:
    """A scenario's LIP run and what the paper's claims read from it."""

    run: LIPRun
    mpc: ISMPC
    first_push: float | None  # [s]
    obstacles: list[tuple[tuple[float, float], tuple[float, float]]]  # (centre, size) [m]

    @property
    def after_push(self) -> list:
        t0 = self.first_push if self.first_push is not None else 0.0
        return [o for o in self.run.outputs if o.time >= t0 - 1e-9]

    @property
    def infeasible_samples(self) -> int:
        """Samples whose QP was not optimal (a fallback gave the references)."""
        return sum(o.status != "optimal" for o in self.run.outputs)

    @property
    def standing(self) -> bool:
        o = self.run.outputs[-1]
        return bool(np.linalg.norm(o.dcm - self.run.zmp[-1]) < STANDING_TOLERANCE)

    @property
    def recovered(self) -> bool:
        return self.standing and all(o.status == "optimal" for o in self.after_push)

    @property
    def crossing(self) -> bool:
        """A footstep went to a crossing region (K2/K3) after the first push."""
        return any(o.used_index is not None and o.support_regions and
                   o.support_regions[o.used_index].kind in ("K2", "K3") for o in self.after_push)

    @property
    def adapted_single_supports(self) -> dict[int, float]:
        """Single-support duration [s] of every step (1-based) whose timing was adapted."""
        return adapted_single_supports(self.run.outputs)


def adapted_single_supports(outputs: list) -> dict[int, float]:
    """Single-support duration [s] of each adapted step (1-based step index): from its first
    single-support sample to its (adapted) touch-down."""
    start: dict[int, float] = {}
    end: dict[int, float] = {}
    for o in outputs:
        if o.phase == "single":
            start.setdefault(o.step_index, o.time)
        if o.timing_adapted:
            end[o.step_index] = o.touchdown_time
    return {n: end[n] - start[n] for n in end if n in start}


def run_scenario_lip(scenario: Scenario, mode: str | None = None, params: dict | None = None) -> LIPScenarioRun:
    """Run ``scenario`` (``mode`` overrides its own; ``params`` adds [params] entries) on the LIP."""
    sc = scenario.with_mode(mode).with_settings(params)
    p = sc.ismpc_params()
    if "com_height" not in sc.params:
        p = p.replace(com_height=HRP4_COM_HEIGHT)
    plan = sc.plan(p, HRP4_LEFT_FOOT, HRP4_RIGHT_FOOT)
    obstacles = [Obstacle(ob.resolved_center(plan), tuple(ob.size[:2])) for ob in sc.obstacles]
    mpc = ISMPC(p, plan, mode=sc.mode)
    kicks = []
    for pu in sc.pushes:
        n = int(round(pu.duration / p.sampling_time))
        dv = (pu.force[0] * p.sampling_time / HRP4_MASS, pu.force[1] * p.sampling_time / HRP4_MASS)
        kicks += [Kick(pu.time + i * p.sampling_time, dv) for i in range(n)]
    run = simulate_lip(mpc, sc.duration, kicks, obstacles)
    return LIPScenarioRun(run, mpc, min((pu.time for pu in sc.pushes), default=None),
                          [(ob.center, ob.size) for ob in obstacles])
