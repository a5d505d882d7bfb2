"""The FMU's outputs: the codes, the output table and the pure functions that compute it (shipped
inside the FMU next to the slave, ``nonconvex_ismpc_fmu_slave``; the interface table is
docs/fmu.md).

Each :class:`OutputGroup` is one small pure function of a :class:`StepResult` (the last MPC
iteration of a doStep) and the ports it fills, in order; :func:`outputs_of` is the whole output
vector in ``OUTPUT_NAMES`` order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

from nonconvex_ismpc_core import KIND_CODES, FootstepPlan, ISMPCParams, MPCOutput

QP_STATUS_CODES = {"optimal": 0, "infeasible": 1, "failed": 2}
FALLBACK_CODES = {"none": 0, "sole": 1, "relaxed": 2}
FOOT_CODES = {"left": 1, "right": 2}
PHASE_CODES = {"double": 0, "single": 1}


@dataclass(frozen=True)
class Port:
    """One FMI variable: ``kind`` is float (Real), int (Integer), bool (Boolean) or str (String)."""

    name: str
    kind: type
    unit: str  # SI unit of a Real, "" for other types
    description: str


@dataclass(frozen=True)
class OutputGroup:
    """Outputs computed together by one pure function of a :class:`StepResult`."""

    calc: Callable[["StepResult"], Sequence[float | int]]
    ports: tuple[Port, ...]


@dataclass(frozen=True)
class StepResult:
    """What one ``doStep`` produced: the last MPC iteration and the total MPC time."""

    last: MPCOutput
    solve_time: float  # [s] wall time of all MPC iterations of the doStep


def com_reference(r: StepResult) -> list[float]:
    o = r.last
    return o.com_pos_ref.tolist() + o.com_vel_ref.tolist() + o.com_acc_ref.tolist()


def zmp_reference(r: StepResult) -> list[float]:
    o = r.last
    return o.zmp_ref.tolist() + o.zmp_vel_ref.tolist()


def foot_references(r: StepResult) -> list[float]:
    o = r.last
    return (o.lfoot_pos_ref.tolist() + [float(o.lfoot_yaw_ref)] + o.lfoot_vel_ref.tolist()
            + o.rfoot_pos_ref.tolist() + [float(o.rfoot_yaw_ref)] + o.rfoot_vel_ref.tolist())


def gait_phase(r: StepResult) -> tuple[int, ...]:
    o = r.last
    return FOOT_CODES[o.support_foot], PHASE_CODES[o.phase], int(o.step_index)


def next_footstep(r: StepResult) -> tuple[float, ...]:
    """First predicted footstep; without one (plan over), the midpoint of the feet references."""
    o = r.last
    if len(o.footsteps):
        return float(o.footsteps[0, 0]), float(o.footsteps[0, 1])
    return 0.5 * (o.lfoot_pos_ref[0] + o.rfoot_pos_ref[0]), 0.5 * (o.lfoot_pos_ref[1] + o.rfoot_pos_ref[1])


def dcm(r: StepResult) -> list[float]:
    return r.last.dcm.tolist()


def region_selection(r: StepResult) -> tuple[int, ...]:
    o = r.last
    n = len(o.region_feasibility)  # one F^k per sub-region (avoids building the world-frame regions)
    selected = 0 if o.selected_index is None else o.selected_index + 1
    return n, int(o.feasible_count), selected, KIND_CODES.get(o.selected_kind, KIND_CODES["piece"])


def feasibility(r: StepResult) -> list[float]:
    return [*map(float, r.last.feasibility.bounds), float(r.last.margin)]


def qp_status(r: StepResult) -> tuple[int, ...]:
    return (QP_STATUS_CODES[r.last.status],)


def fallback(r: StepResult) -> tuple[float | int, ...]:
    o = r.last
    used = o.support_regions[o.used_index].kind if o.used_index is not None and o.support_regions else "none"
    return (FALLBACK_CODES[o.fallback], float(o.zmp_box_growth[0]), float(o.zmp_box_growth[1]),
            KIND_CODES.get(used, KIND_CODES["piece"]))


def step_timing(r: StepResult) -> tuple[float | int, ...]:
    o = r.last
    return float(o.touchdown_time), int(o.timing_adapted)


def solve_time(r: StepResult) -> tuple[float, ...]:
    return (r.solve_time,)


def rest_outputs(params: ISMPCParams, plan: FootstepPlan) -> list[float | int]:
    """Outputs before the first doStep: the robot standing on the initial feet."""
    lf, rf = plan.left_foot, plan.right_foot
    mx, my = 0.5 * (lf[0] + rf[0]), 0.5 * (lf[1] + rf[1])
    nxt = plan.steps[0].target if plan.steps else (mx, my)
    out: dict[str, float | int] = {n: 0.0 for n in ALL_REAL_OUTPUTS}
    out.update(touchdown_time=plan.steps[0].t_end if plan.steps else 0.0)
    out.update(com_ref_x=mx, com_ref_y=my, com_ref_z=params.com_height, zmp_ref_x=mx, zmp_ref_y=my,
               lfoot_ref_x=lf[0], lfoot_ref_y=lf[1], rfoot_ref_x=rf[0], rfoot_ref_y=rf[1],
               next_footstep_x=nxt[0], next_footstep_y=nxt[1], dcm_x=mx, dcm_y=my,
               feas_xu_min=mx, feas_xu_max=mx, feas_yu_min=my, feas_yu_max=my)
    out.update(support_foot=FOOT_CODES[plan.support_foot_at(0.0)], phase=PHASE_CODES["double"], step_index=0,
               region_count=0, feasible_count=0, selected_region=0, selected_region_kind=KIND_CODES["none"],
               qp_status=QP_STATUS_CODES["optimal"], fallback_qp=FALLBACK_CODES["none"],
               used_region_kind=KIND_CODES["none"], timing_adapted=0)
    return [out[n] for n in OUTPUT_NAMES]


def _xyz(prefix: str, unit: str, what: str, axes: str = "xyz") -> list[Port]:
    return [Port(f"{prefix}{a}", float, unit, f"{what} {a[-1]} [{unit}]") for a in axes.split()]


# The output table: each group's function returns the values of its ports, in order.
OUTPUT_GROUPS: tuple[OutputGroup, ...] = (
    OutputGroup(com_reference, tuple(
        _xyz("com_ref_", "m", "CoM position reference at t+h,", "x y z")
        + _xyz("com_ref_", "m/s", "CoM velocity reference at t+h,", "vx vy vz")
        + _xyz("com_ref_", "m/s2", "CoM acceleration reference at t+h (LIP: eta^2 (c - z)),", "ax ay az"))),
    OutputGroup(zmp_reference, tuple(
        _xyz("zmp_ref_", "m", "ZMP reference at t+h,", "x y")
        + _xyz("zmp_ref_", "m/s", "ZMP velocity (the MPC input, constant over the last sample),", "vx vy"))),
    OutputGroup(foot_references, tuple(
        _xyz("lfoot_ref_", "m", "left sole position reference at t+h,", "x y z")
        + [Port("lfoot_ref_yaw", float, "rad", "left sole yaw reference at t+h [rad] (0: orientations not supported yet)")]
        + _xyz("lfoot_ref_", "m/s", "left sole velocity reference at t+h,", "vx vy vz")
        + _xyz("rfoot_ref_", "m", "right sole position reference at t+h,", "x y z")
        + [Port("rfoot_ref_yaw", float, "rad", "right sole yaw reference at t+h [rad] (0: orientations not supported yet)")]
        + _xyz("rfoot_ref_", "m/s", "right sole velocity reference at t+h,", "vx vy vz"))),
    OutputGroup(gait_phase, (
        Port("support_foot", int, "", "support (stance) foot of the running step: 1 left, 2 right"),
        Port("phase", int, "", "gait phase at t: 0 double support, 1 single support"),
        Port("step_index", int, "", "1-based number of the running step (0 before the first doStep, n_steps after the plan)"),
    )),
    OutputGroup(next_footstep, tuple(_xyz(
        "next_footstep_", "m", "first predicted footstep (feet-reference midpoint when none is left),", "x y"))),
    OutputGroup(dcm, tuple(_xyz("dcm_", "m", "measured DCM x_u = x_c + xdot_c / eta (input of the feasibility check),", "x y"))),
    OutputGroup(region_selection, (
        Port("region_count", int, "", "number of first-footstep sub-regions considered"),
        Port("feasible_count", int, "", "number of feasible sub-regions (DCM inside F^k)"),
        Port("selected_region", int, "", "selected sub-region, 1-based (0: none feasible, fallback QP)"),
        Port("selected_region_kind", int, "", "kind of the selected sub-region: "
             + ", ".join(f"{code} {kind}" for kind, code in sorted(KIND_CODES.items(), key=lambda kv: kv[1]))),
    )),
    OutputGroup(feasibility, (
        Port("feas_xu_min", float, "m", "F^k of the sub-region in the QP (selected, or least infeasible): x_u lower bound [m]"),
        Port("feas_xu_max", float, "m", "F^k of the sub-region in the QP: x_u upper bound [m]"),
        Port("feas_yu_min", float, "m", "F^k of the sub-region in the QP: y_u lower bound [m]"),
        Port("feas_yu_max", float, "m", "F^k of the sub-region in the QP: y_u upper bound [m]"),
        Port("feas_margin", float, "m", "signed distance of the DCM to the boundary of that F^k, > 0 inside [m]"),
    )),
    OutputGroup(qp_status, (Port("qp_status", int, "", "QP status: 0 optimal, 1 infeasible (a fallback QP in use, see fallback_qp), 2 solver failure"),)),
    OutputGroup(fallback, (
        Port("fallback_qp", int, "", "QP that gave the references: 0 the paper's, 1 sole (ZMP box grown, stability hard), 2 relaxed (stability slack)"),
        Port("zmp_box_growth_x", float, "m", "growth of the ZMP box half width x in the fallback QP [m] (0: the paper's box)"),
        Port("zmp_box_growth_y", float, "m", "growth of the ZMP box half width y in the fallback QP [m]"),
        Port("used_region_kind", int, "", "kind of the sub-region in the QP (selected, or the least infeasible in a fallback), codes as selected_region_kind"),
    )),
    OutputGroup(step_timing, (
        Port("touchdown_time", float, "s", "touch-down of the running step (after the plan: of the last one), "
             "as adapted by the step-timing adaptation or as planned [s]"),
        Port("timing_adapted", int, "", "1 when the running step's single support was shortened "
             "(timing_adaptation), 0 otherwise"),
    )),
    OutputGroup(solve_time, (Port("solve_time", float, "s", "wall time of the MPC iterations of the last doStep [s] (not reproducible)"),)),
)
ALL_REAL_OUTPUTS = tuple(p.name for g in OUTPUT_GROUPS for p in g.ports if p.kind is float)


OUTPUT_NAMES = tuple(p.name for g in OUTPUT_GROUPS for p in g.ports)
OUTPUT_INDEX = {n: i for i, n in enumerate(OUTPUT_NAMES)}
OUTPUT_KINDS = tuple(p.kind for g in OUTPUT_GROUPS for p in g.ports)
_CALCS = tuple(g.calc for g in OUTPUT_GROUPS)


def outputs_of(result: StepResult) -> list[float | int]:
    """All outputs, in OUTPUT_NAMES order (a flat list: cheaper than a dict at 100 Hz)."""
    out: list[float | int] = []
    for calc in _CALCS:
        out += calc(result)
    return out


def first_non_finite(outputs: list[float | int]) -> str | None:
    if math.isfinite(sum(outputs)):  # fast path (a NaN or inf anywhere makes the sum non-finite)
        return None
    for name, v in zip(OUTPUT_NAMES, outputs):
        if not math.isfinite(v):
            return name
    return None
