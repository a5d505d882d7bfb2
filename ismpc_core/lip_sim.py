"""Closed-loop simulation of the MPC on an ideal LIP plant (for tests, demos, benchmarks).

The plant is the exact discrete LIP of :mod:`ismpc_core.lip` driven by the
MPC's first ZMP velocity; a *kick* adds an instantaneous CoM velocity change
[m/s] at a given sample, the LIP equivalent of a short push
(``dv = F dt / m``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from .controller import ISMPC, MPCOutput
from .decomposition import Obstacle
from .lip import discrete_lip
from .params import ISMPCParams
from .plan import FootstepPlan


@dataclass
class Kick:
    time: float  # [s]
    dv: tuple[float, float]  # CoM velocity change (x, y) [m/s]


@dataclass
class LIPRun:
    outputs: list[MPCOutput] = field(default_factory=list)
    com: list[np.ndarray] = field(default_factory=list)  # plant CoM (x, y) before each step [m]
    zmp: list[np.ndarray] = field(default_factory=list)  # plant ZMP after each step [m]

    @property
    def statuses(self) -> list[str]:
        return [o.status for o in self.outputs]


def simulate_lip(
    mpc: ISMPC,
    duration: float,
    kicks: Sequence[Kick] = (),
    obstacles: Sequence[Obstacle] = (),
    on_step: Callable[[MPCOutput], None] | None = None,
) -> LIPRun:
    """Run ``mpc`` in closed loop with an ideal LIP for ``duration`` seconds."""
    p = mpc.params
    A, B = discrete_lip(p.eta, p.sampling_time)
    st = mpc.state
    x = np.array([st.zmp[0], 0.0, st.zmp[0]])
    y = np.array([st.zmp[1], 0.0, st.zmp[1]])
    run = LIPRun()
    kick_at = {int(round(k.time / p.sampling_time)): k for k in kicks}
    for _ in range(int(round(duration / p.sampling_time))):
        k = mpc.state.k
        if k in kick_at:
            x[1] += kick_at[k].dv[0]
            y[1] += kick_at[k].dv[1]
        run.com.append(np.array([x[0], y[0]]))
        out = mpc.step([x[0], y[0], p.com_height], [x[1], y[1], 0.0], [x[2], y[2]], obstacles)
        x = A @ x + B * out.zmp_vel_ref[0]
        y = A @ y + B * out.zmp_vel_ref[1]
        run.outputs.append(out)
        run.zmp.append(np.array([x[2], y[2]]))
        if on_step is not None:
            on_step(out)
    return run


def lateral_kick_between_k1_and_k2(params: ISMPCParams, plan: FootstepPlan, t_kick: float) -> tuple[float, float]:
    """CoM velocity kick [m/s] putting the DCM between F^k(K1) and F^k(K2) at ``t_kick``.

    Midway between the two feasibility regions' outer y-bounds (towards the
    support foot) and inside both x-ranges: outside F^k(K1), inside F^k(K2).
    """
    mpc = ISMPC(params, plan, mode="nonconvex")
    run = simulate_lip(mpc, t_kick)
    o = run.outputs[-1]
    it = mpc.prepare([*o.com_pos_ref[:2], params.com_height], [*o.com_vel_ref[:2], 0.0], o.zmp_ref)
    kinds = [r.kind for r in it.regions]
    k1 = it.region_feasibility[kinds.index("K1")].bounds
    k2 = it.region_feasibility[kinds.index("K2")].bounds
    ty = 0.5 * (k1[3] + k2[3]) if it.stance_foot == "left" else 0.5 * (k1[2] + k2[2])
    tx = 0.5 * (max(k1[0], k2[0]) + min(k1[1], k2[1]))
    return (tx - it.dcm[0]) * params.eta, (ty - it.dcm[1]) * params.eta
