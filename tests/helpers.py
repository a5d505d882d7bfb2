"""Factories shared by the tests: MPC instances at arbitrary instants and random states."""

from __future__ import annotations

import numpy as np

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams


def mpc_at(params: ISMPCParams, k: int, mode: str = "standard", n_steps: int = 8, stride_x: float = 0.2,
           first_swing: str = "right", crossing: bool = True, solver: str = "daqp") -> ISMPC:
    """A fresh MPC on a straight walk, moved to sample ``k`` (candidate footsteps taken as landed)."""
    plan = FootstepPlan.from_walk(params, stride_x=stride_x, n_steps=n_steps, first_swing=first_swing)
    mpc = ISMPC(params, plan, mode=mode, crossing=crossing, solver=solver)
    mpc.state.k = int(k)
    return mpc


def box_centre(mpc: ISMPC, zmp_guess=None) -> np.ndarray:
    """Centre of the moving ZMP box at the current instant [m] (from the plan's candidates)."""
    from ismpc_core.zmp_constraint import centre_rows

    plan = mpc.plan
    t = np.array([mpc.time])
    M = centre_rows(plan.anchor_weights, plan.ramp_starts, plan.ramp_durations, t)
    return np.array([(M @ mpc.state.landed[0])[0], (M @ mpc.state.landed[1])[0]])
