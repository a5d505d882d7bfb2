"""A scenario resolved once for a robot: what the plant and the gait-generator FMU are given.

A :class:`~cosim.scenario.Scenario` may place obstacles relative to planned footsteps
(``at_footstep``), and the plan starts from the robot's initial feet, which only the plant knows.
:func:`resolve` turns it, with those feet, into plain data computed in one place: the FMU's
parameter values, the ``ISMPCParams`` they mean (the FMU's own conversion,
``nonconvex_ismpc_fmu_ports.ismpc_values``), the footstep plan, the obstacle boxes at their world
positions and the pushes at absolute times. The master builds the plant from it and sets the
FMU's parameters from it; the summary and the plots read the plan from it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmu_src.nonconvex_ismpc_fmu_ports import ismpc_values
from ismpc_core import FootstepPlan, ISMPCParams

from .scenario import Push, Scenario

Feet = tuple[tuple[float, float], tuple[float, float]]  # ((left x, y), (right x, y)) [m]
#: an obstacle box as the plant takes it: ((x, y) centre on the ground, (sx, sy, sz) size) [m]
ObstacleSpec = tuple[tuple[float, float], tuple[float, float, float]]


@dataclass(frozen=True)
class ResolvedScenario:
    """A scenario for one robot and mode, with everything relative made absolute."""

    scenario: Scenario  # with the mode applied
    mode: str  # "nonconvex" or "standard"
    initial_feet: Feet  # [m]
    #: the FMU parameters the run sets (the scenario's walk and [params], the mode, the initial
    #: feet and the CoM height); ``plan_file`` is added by whoever writes :attr:`footsteps` to a file
    fmu_parameters: dict[str, Any]
    params: ISMPCParams  # what the FMU makes of fmu_parameters
    plan: FootstepPlan
    footsteps: tuple[tuple[float, float, str], ...] | None  # an explicit plan (x [m], y [m], foot); None: straight walk
    obstacles: tuple[ObstacleSpec, ...]  # world frame [m]
    pushes: tuple[Push, ...]  # at absolute times [s]

    def plan_file(self, folder: Path) -> str:
        """Write the explicit footstep plan for the FMU's ``plan_file`` into ``folder`` (format:
        docs/fmu.md) and return its path; "" for a straight walk (the FMU plans it itself)."""
        if self.footsteps is None:
            return ""
        path = Path(folder) / "plan.json"
        (lx, ly), (rx, ry) = self.initial_feet
        path.write_text(json.dumps({"footsteps": [{"x": x, "y": y, "foot": f} for x, y, f in self.footsteps],
                                    "left_foot": [lx, ly], "right_foot": [rx, ry]}))
        return str(path)


def resolve(scenario: Scenario, initial_feet: Feet, com_height: float | None = None,
            mode: str | None = None) -> ResolvedScenario:
    """Resolve ``scenario`` for a robot whose soles start at ``initial_feet`` [m] and whose CoM
    stands at ``com_height`` [m] (the FMU's ``com_height`` unless ``[params]`` sets it; None:
    the library's default). ``mode`` overrides the scenario's."""
    sc = scenario.with_mode(mode)
    (lx, ly), (rx, ry) = ((float(a), float(b)) for a, b in initial_feet)
    p: dict[str, Any] = {
        "nonconvex": sc.mode == "nonconvex",
        "initial_left_foot_x": lx, "initial_left_foot_y": ly,
        "initial_right_foot_x": rx, "initial_right_foot_y": ry,
        "stride_x": sc.stride_x, "stride_y": sc.stride_y, "n_steps": sc.n_steps,
        "first_swing_right": sc.first_swing == "right",
    }  # fmt: skip
    if com_height is not None:
        p["com_height"] = float(com_height)
    p.update(sc.params)
    params = ISMPCParams(**ismpc_values(p))
    plan = sc.plan(params, (lx, ly), (rx, ry))
    obstacles = tuple((ob.resolved_center(plan), ob.size) for ob in sc.obstacles)
    return ResolvedScenario(sc, sc.mode, ((lx, ly), (rx, ry)), p, params, plan, sc.footsteps, obstacles, sc.pushes)
