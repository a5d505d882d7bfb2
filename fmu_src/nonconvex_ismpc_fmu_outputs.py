"""The FMU's outputs: the pure functions that compute them (shipped inside the FMU next to the
slave, ``nonconvex_ismpc_fmu_slave``).

The outputs and their codes are declared in :mod:`nonconvex_ismpc_fmu_ports` in groups; each
group is computed by one small pure function of a :class:`StepResult` (the last MPC iteration of
a doStep), :data:`CALCS` under the group's name, which returns the group's values in order;
:func:`outputs_of` is the whole output vector in ``OUTPUT_NAMES`` order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

from nonconvex_ismpc_core import FootstepPlan, ISMPCParams, MPCOutput
from nonconvex_ismpc_fmu_ports import OUTPUT_GROUPS, OUTPUTS, FallbackQP, Foot, Phase, QPStatus, RegionKind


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


def _codes(enum: type) -> dict[str, int]:
    """name -> code as a plain int: the outputs are ints (the FMU state checks their types), and a
    dict lookup is the cheapest at 100 Hz."""
    return {m.name: int(m) for m in enum}


_FOOT, _PHASE, _QP_STATUS, _FALLBACK, _KIND = map(_codes, (Foot, Phase, QPStatus, FallbackQP, RegionKind))
_PIECE = int(RegionKind.piece)


def _kind(kind: str) -> int:
    """The code of a region kind; any other label is a piece of K1 cut by obstacles."""
    return _KIND.get(kind, _PIECE)


def gait_phase(r: StepResult) -> tuple[int, ...]:
    o = r.last
    return _FOOT[o.support_foot], _PHASE[o.phase], int(o.step_index)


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
    return n, int(o.feasible_count), selected, _kind(o.selected_kind)


def feasibility(r: StepResult) -> list[float]:
    return [*map(float, r.last.feasibility.bounds), float(r.last.margin)]


def qp_status(r: StepResult) -> tuple[int, ...]:
    return (_QP_STATUS[r.last.status],)


def fallback(r: StepResult) -> tuple[float | int, ...]:
    o = r.last
    used = o.support_regions[o.used_index].kind if o.used_index is not None and o.support_regions else "none"
    return _FALLBACK[o.fallback], float(o.zmp_box_growth[0]), float(o.zmp_box_growth[1]), _kind(used)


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
    out.update(support_foot=_FOOT[plan.support_foot_at(0.0)], phase=int(Phase.double), step_index=0,
               region_count=0, feasible_count=0, selected_region=0, selected_region_kind=int(RegionKind.none),
               qp_status=int(QPStatus.optimal), fallback_qp=int(FallbackQP.none),
               used_region_kind=int(RegionKind.none), timing_adapted=0)
    return [out[n] for n in OUTPUT_NAMES]


#: group name -> the function computing its ports' values, in order
CALCS: dict[str, Callable[[StepResult], Sequence[float | int]]] = {
    "com_reference": com_reference, "zmp_reference": zmp_reference, "foot_references": foot_references,
    "gait_phase": gait_phase, "next_footstep": next_footstep, "dcm": dcm, "region_selection": region_selection,
    "feasibility": feasibility, "qp_status": qp_status, "fallback": fallback, "step_timing": step_timing,
    "solve_time": solve_time,
}
if set(CALCS) != {g for g, _ in OUTPUT_GROUPS}:  # at import: build_fmu.py fails rather than the FMU
    raise ImportError(f"output groups without a function or functions without a group: "
                      f"{sorted(set(CALCS) ^ {g for g, _ in OUTPUT_GROUPS})}")
_CALCS = tuple(CALCS[g] for g, _ in OUTPUT_GROUPS)
ALL_REAL_OUTPUTS = tuple(p.name for p in OUTPUTS if p.type is float)
OUTPUT_NAMES = tuple(p.name for p in OUTPUTS)
OUTPUT_INDEX = {n: i for i, n in enumerate(OUTPUT_NAMES)}
OUTPUT_KINDS = tuple(p.type for p in OUTPUTS)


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
