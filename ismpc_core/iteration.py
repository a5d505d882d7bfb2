"""The data of one IS-MPC iteration: the controller's state, what is known before the QP, and
the references and diagnostics it returns (SI units; see docs/architecture.md)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .feasibility import AxisFeasibility, FeasibilityRegion, feasibility_region
from .axis_model import AxisModel
from .regions import ConvexRegion
from .selection import Selection
from .swing import SwingPlan


@dataclass
class ControllerState:
    """Everything that changes between two ``step`` calls."""

    k: int
    landed: np.ndarray  # (2, n_p) footstep vectors (x row, y row): initial feet + landed targets [m]
    feet_pos: dict[str, np.ndarray]  # foot reference positions (3,) [m]
    feet_vel: dict[str, np.ndarray]  # (3,) [m/s]
    zmp: np.ndarray  # last ZMP reference (2,) [m], used when no measurement is given
    warm: dict[str, np.ndarray | None] = field(default_factory=dict)  # previous QP solutions
    warm_dual: dict[str, np.ndarray | None] = field(default_factory=dict)  # their multipliers (sole QP)
    warm_key: tuple = ()
    swing: SwingPlan = field(default_factory=SwingPlan)
    swing_step_index: int = -1
    #: how far the plan's clock runs ahead of ``k delta``: the sum of the touch-downs brought
    #: forward by the step-timing adaptation (later steps keep their durations) [s]
    clock_shift: float = 0.0
    #: the step whose single support was last shortened (0-based; -1: none)
    adapted_step: int = -1
    #: the clock shift when the running step ``timing_step`` began [s]
    step_shift: float = 0.0
    timing_step: int = -1
    #: (step, swing duration, elapsed offset) [s] of a re-timed swing (see timing.retimed_swing_clock)
    swing_clock: tuple[int, float, float] | None = None
    #: the coming single support's shortening decided in the running double support [s]: the
    #: later ramps come that much earlier, the running one keeps its timing (docs/timing.md,
    #: "Double support"); folded into ``clock_shift`` when that single support begins
    ds_shift: float = 0.0


@dataclass
class Iteration:
    """Everything known before the QP at ``t_k``: models, sub-regions, F^k, selection."""

    t_k: float  # the plan's clock [s]: k delta + the clock shift of the step-timing adaptation
    n: int  # 0-based index of the running step (n_steps after the plan)
    phase: str
    stance_foot: str
    stance: np.ndarray  # f^0 (2,) [m]
    decision: np.ndarray  # indices into p of the decision footsteps
    models: tuple[AxisModel, AxisModel]
    com_pos: np.ndarray
    com_vel: np.ndarray
    zmp: np.ndarray
    dcm: np.ndarray  # (x_u, y_u) [m]
    axis_feasibility: tuple[AxisFeasibility, AxisFeasibility]
    regions: list[ConvexRegion]  # first-footstep displacement regions, support frame
    region_feasibility: list[FeasibilityRegion]  # F^k(K_nu)
    selection: Selection | None
    selection_time_s: float = 0.0  # decomposition + feasibility check + selection (not the reach cut) [s]
    #: the running double-support ramp held back (its index, by how much [s]; the models are the
    #: plan read that much ahead of ``t_k``), or None (ISMPC.plan_clock)
    held: tuple[int, float] | None = None

    def fk(self, index: int | None) -> FeasibilityRegion:
        """F^k with sub-region ``index`` for the first footstep (``None``/no footstep: none)."""
        if index is None or not len(self.decision):
            return feasibility_region(*self.axis_feasibility, None)
        return self.region_feasibility[index]


@dataclass
class MPCOutput:
    """References and diagnostics of one iteration (SI units; see docs/architecture.md)."""

    time: float
    com_pos_ref: np.ndarray
    com_vel_ref: np.ndarray
    com_acc_ref: np.ndarray
    zmp_ref: np.ndarray
    zmp_vel_ref: np.ndarray
    lfoot_pos_ref: np.ndarray
    lfoot_vel_ref: np.ndarray
    lfoot_yaw_ref: float
    rfoot_pos_ref: np.ndarray
    rfoot_vel_ref: np.ndarray
    rfoot_yaw_ref: float
    support_foot: str
    phase: str
    step_index: int
    dcm: np.ndarray
    footsteps: np.ndarray  # (F, 2) predicted footsteps [m]
    status: str  # "optimal" | "infeasible" | "failed"
    solve_time_s: float  # the whole iteration [s]
    selection_time_s: float  # decomposition + feasibility check + selection [s]
    support_regions: list[ConvexRegion]  # first-footstep displacement sub-regions, support frame
    stance: np.ndarray  # support foot f^0 (2,) [m]
    region_feasibility: list[FeasibilityRegion]
    selected_index: int | None  # None when no sub-region is feasible
    used_index: int | None  # the sub-region in the QP (selected or least infeasible)
    feasible_count: int
    feasibility: FeasibilityRegion  # F^k of the used sub-region (or without footsteps)
    margin: float  # signed margin of the DCM in ``feasibility`` [m]
    zmp_box_centre: np.ndarray  # (2,) centre of the current ZMP box [m]
    fallback: str = "none"  # "none" | "sole" | "relaxed": the QP that gave the references
    zmp_box_growth: np.ndarray = field(default_factory=lambda: np.zeros(2))  # (2,) [m], see sole_margin
    #: the running step's touch-down (after the plan: the last one), adapted or planned [s]
    touchdown_time: float = 0.0
    #: the running step's single support was shortened by the step-timing adaptation
    timing_adapted: bool = False

    @property
    def regions(self) -> list[ConvexRegion]:
        """The sub-regions in the world frame (positions of the first footstep) [m]."""
        return [r.translated(self.stance) for r in self.support_regions]

    @property
    def next_footstep(self) -> np.ndarray:
        return self.footsteps[0] if len(self.footsteps) else np.full(2, np.nan)

    @property
    def selected_kind(self) -> str:
        return self.support_regions[self.selected_index].kind if self.selected_index is not None else "none"
