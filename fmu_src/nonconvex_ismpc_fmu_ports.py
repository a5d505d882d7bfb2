"""The NonConvexISMPC FMU's interface as data: every parameter, input and output once, and the codes.

Shipped in the FMU's ``resources/`` next to the slave (product-unique module name, since every
Python FMU of a host shares one interpreter). The slave declares its FMI variables from
:data:`PARAMETERS`, :data:`INPUTS` and :data:`OUTPUTS`; the range checks (module
``nonconvex_ismpc_fmu_inputs``), the tables of docs/fmu.md and the FMU's
``documentation/index.html`` (``build_fmu.py --doc-table``) are read from the same records. A host
imports it from the checkout as ``fmu_src.nonconvex_ismpc_fmu_ports`` for the code enums; names,
types, units and start values are also in the model description.

Every range is physical (a humanoid, a world frame of 1000 km, a 60 s horizon) and far from the
defaults; it exists because beyond it the computation overflows, runs out of memory or never
returns (``gravity = 1e308`` makes ``com_ref_ax`` infinite, ``sampling_time = 1e-4`` a
25,000-sample QP, ``n_steps = 2**31 - 1`` a plan that is never built).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Mapping

if __name__ == "nonconvex_ismpc_fmu_ports":  # inside the FMU: resources/ holds the library renamed
    from nonconvex_ismpc_core import KIND_CODES, ISMPCParams
else:  # imported from the checkout (fmu_src.nonconvex_ismpc_fmu_ports), next to the library itself
    from ismpc_core import KIND_CODES, ISMPCParams

MODEL = "NonConvexISMPC"
DESCRIPTION = "Non-convex IS-MPC humanoid gait generation (feasibility-driven sub-region selection)"
VERSION = "0.1.0"

# ---------------------------------------------------------------------------
# Codes of the Integer outputs
# ---------------------------------------------------------------------------


class QPStatus(IntEnum):
    """``qp_status``: how the last QP went."""

    optimal = 0
    infeasible = 1  # no sub-region feasible or the QP rejected: a fallback QP (fallback_qp) gave the references
    failed = 2  # the solver failed: references from the candidate footsteps, zero ZMP velocity


class FallbackQP(IntEnum):
    """``fallback_qp``: which QP gave the references."""

    none = 0  # the paper's QP
    sole = 1  # ZMP box grown by zmp_box_growth_x/y up to the sole's edges, stability constraint hard
    relaxed = 2  # box grown to the sole, stability constraint softened by a slack (fallback_slack_weight)


class Foot(IntEnum):
    """``support_foot``: the stance foot of the running step (after the plan: the one that landed last)."""

    left = 1
    right = 2


class Phase(IntEnum):
    """``phase``: the gait phase at t."""

    double = 0  # double support
    single = 1  # single support


#: ``selected_region_kind``, ``used_region_kind``: the library's region kinds (K1 ... K1r, a
#: "piece" of K1 cut by two or more obstacles, "none")
RegionKind = IntEnum("RegionKind", KIND_CODES)
RegionKind.__doc__ = "``selected_region_kind``, ``used_region_kind``: kind of a sub-region (the library's KIND_CODES)."

#: output -> its code enum
CODES: dict[str, type[IntEnum]] = {
    "support_foot": Foot, "phase": Phase, "selected_region_kind": RegionKind, "qp_status": QPStatus,
    "fallback_qp": FallbackQP, "used_region_kind": RegionKind,
}


def code_list(enum: type[IntEnum]) -> str:
    """``"0 optimal, 1 infeasible, 2 failed"``: the codes as the descriptions write them."""
    return ", ".join(f"{int(m)} {m.name}" for m in enum)


# ---------------------------------------------------------------------------
# Ports
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Range:
    """Accepted closed range ``[lo, hi]`` of a variable and why it is there."""

    lo: float
    hi: float
    why: str


@dataclass(frozen=True)
class Port:
    """One FMI variable.

    ``type`` is float (Real), int (Integer), bool (Boolean) or str (String); ``unit`` the SI unit
    of a Real ("" otherwise); ``start`` its default (None for outputs: they start at the
    standing configuration, computed by the slave); ``range`` the accepted values (None: any the
    library accepts); ``ismpc`` marks a parameter that is the ISMPCParams field of the same name.
    """

    name: str
    causality: str  # "parameter", "input" or "output"
    type: type
    unit: str
    description: str
    start: Any = None
    range: Range | None = None
    ismpc: bool = False


WORLD = 1.0e6  # [m] positions (world frame): 1000 km, where doubles still resolve 1e-10 m
STEP = 10.0  # [m] sizes of a foot, a box, a stride
DURATION = 60.0  # [s] horizons and step timing
WEIGHT = 1.0e12  # [-] QP weights (the defaults are 1e4 and 1e8)
#: Samples of the preview horizon (preview_horizon / sampling_time): the QPs have about this many
#: rows; the default is 250.
MAX_HORIZON_SAMPLES = 1000
#: Footsteps of a plan (n_steps, or the footsteps of plan_file): the plan and the horizon model
#: are O(steps) in memory; a 100,000-step walk initializes in about 2 s (2**31 steps never would).
MAX_PLAN_STEPS = 100_000
#: Size of plan_file [bytes] (a 100,000-step plan is about 5 MB of JSON).
MAX_PLAN_FILE_BYTES = 64 * 2**20
#: Obstacle inputs obstacle1_* .. obstacleN_*
N_OBSTACLES = 4

POSITION = Range(-WORLD, WORLD, "positions in a 1000 km world frame")
SIZE = Range(0.0, STEP, "sizes of feet, boxes, steps")
SIGNED_SIZE = Range(-STEP, STEP, "sizes of feet, boxes, steps")
TIMING = Range(0.0, DURATION, "horizons and step timing")
QP_WEIGHT = Range(0.0, WEIGHT, "QP weights; larger ones ruin the QP's conditioning")
OBSTACLE_SIZE = Range(0.0, 100.0, "an obstacle's size (must also be > 0)")

_D = ISMPCParams()  # the paper's defaults (Sect. V), the library's


def _ismpc(name: str, unit: str, description: str, range: Range | None) -> Port:
    t = type(getattr(_D, name))
    return Port(name, "parameter", t, unit if t is float else "", description, getattr(_D, name), range, ismpc=True)


def _par(name: str, t: type, unit: str, description: str, start: Any, range: Range | None = None) -> Port:
    return Port(name, "parameter", t, unit, description, start, range)


PARAMETERS: tuple[Port, ...] = (
    _ismpc("com_height", "m", "constant CoM height z_c",
           Range(0.1, 10.0, "a humanoid's CoM height; keeps eta = sqrt(g / z_c) in [0.1, 32] 1/s")),
    _ismpc("gravity", "m/s2", "gravity g", Range(0.1, 100.0, "from a small moon to 10 g")),
    _ismpc("footprint_x", "m", "ZMP box size d_z along x (moving constraint)", SIZE),
    _ismpc("footprint_y", "m", "ZMP box size d_z along y", SIZE),
    _ismpc("sampling_time", "s", "MPC sampling time delta = the communication step", Range(1e-4, 1.0, "the MPC period")),
    _ismpc("control_horizon", "s", "control horizon T_c (multiple of sampling_time)", TIMING),
    _ismpc("preview_horizon", "s", "preview horizon T_p (>= control_horizon)", TIMING),
    _ismpc("step_duration", "s", "step duration T_s", TIMING),
    _ismpc("double_support_duration", "s", "double-support duration T_ds (< step_duration)", TIMING),
    _ismpc("initial_double_support_duration", "s",
           "duration of the first double support (ZMP from the feet midpoint)", TIMING),
    _ismpc("kar_x", "m", "kinematic box K-bar size d_a along x", SIZE),
    _ismpc("kar_y", "m", "kinematic box K-bar size d_a along y", SIZE),
    _ismpc("lateral_displacement", "m", "lateral displacement ell of K-bar", SIZE),
    _ismpc("crossing_x", "m", "size along x of the crossing regions K2 (front) / K3 (back)", SIZE),
    _ismpc("crossing_y", "m", "size along y of the crossing regions K2 / K3", SIZE),
    _ismpc("foot_length", "m", "sole length (obstacle inflation, crossing swing)", SIZE),
    _ismpc("foot_width", "m", "sole width", SIZE),
    _ismpc("obstacle_margin", "m", "clearance added around an inflated obstacle", SIZE),
    _ismpc("min_region_size", "m", "sub-regions thinner than this are dropped", SIZE),
    _ismpc("footstep_weight", "1", "footstep tracking weight beta", QP_WEIGHT),
    _ismpc("fallback_slack_weight", "1", "weight of the stability-constraint slack in the fallback QP", QP_WEIGHT),
    _ismpc("step_height", "m", "swing-foot apex height", SIZE),
    _ismpc("crossing_offset_y", "m", "lateral offset of K2/K3 from the support foot, towards the crossing side",
           SIGNED_SIZE),
    _ismpc("zmp_centering_weight", "1", "weight of the optional ZMP-centring cost (0: the paper's cost)", QP_WEIGHT),
    _ismpc("swing_max_speed", "m/s", "swing-foot reach: first footstep within this speed x time to touch-down",
           Range(0.0, 100.0, "a swing foot's speed")),
    _ismpc("swing_max_accel", "m/s2", "limit of the swing foot's horizontal acceleration per axis (time-scaled "
           "swing, reach box, shortest step); 0: no limit (the quintic)", Range(0.0, 1000.0, "a swing foot's acceleration")),
    _ismpc("tail", "", "stability-constraint tail: anticipative, truncated or periodic", None),
    _ismpc("crossing_swing", "", "swing path of a crossing step: around (the stance sole), tangent "
           "(the shortest route around it) or direct", None),
    _ismpc("fallback_use_sole", "", "outside every F^k, first let the ZMP use the whole sole (stability kept hard)",
           None),
    _ismpc("timing_adaptation", "", "when no sub-region is feasible, shorten the running step's single "
           "support jointly with the sub-region (the paper's future work; false: the paper's method)", None),
    _ismpc("min_single_support", "s", "shortest single support of a step shortened by timing_adaptation", TIMING),
    _ismpc("timing_margin", "m", "how far inside F^k timing_adaptation puts the DCM, where it can", SIZE),
    _par("nonconvex", bool, "", "true: non-convex IS-MPC (KAR decomposition); false: standard IS-MPC (K-bar only)",
         True),
    _par("crossing_regions", bool, "", "in non-convex mode, include the crossing regions K2, K3", True),
    _par("qp_solver", str, "", "QP solver: daqp (default, direct) or a qpsolvers backend name", "daqp"),
    _par("stride_x", float, "m", "straight walk: forward stride per step", 0.2, SIGNED_SIZE),
    _par("stride_y", float, "m", "straight walk: lateral stride per step (added to +-ell)", 0.0, SIGNED_SIZE),
    _par("n_steps", int, "", "straight walk: number of steps (>= 0)", 12, Range(0, MAX_PLAN_STEPS, "plan size")),
    _par("first_swing_right", bool, "", "straight walk: the right foot swings first", True),
    _par("plan_file", str, "", "optional JSON footstep plan (path or file: URI); empty: straight walk", ""),
    *(_par(f"initial_{foot}_foot_{axis}", float, "m", f"initial {foot} sole position {axis}",
           (1.0 if foot == "left" else -1.0) * _D.lateral_displacement / 2 if axis == "y" else 0.0, POSITION)
      for foot in ("left", "right") for axis in ("x", "y")),
)


def _in(name: str, unit: str, description: str, start: Any, range: Range | None, t: type = float) -> Port:
    return Port(name, "input", t, unit, description, start, range)


CoM_SPEED = Range(-100.0, 100.0, "a CoM speed")
#: The measured state, in the order of the MPC's arguments (CoM position, velocity, ZMP)
STATE_INPUTS: tuple[Port, ...] = (
    _in("com_x", "m", "measured CoM position x", 0.0, POSITION),
    _in("com_y", "m", "measured CoM position y", 0.0, POSITION),
    _in("com_z", "m", "measured CoM height (checked finite; the LIP uses com_height)", _D.com_height, POSITION),
    _in("com_vx", "m/s", "measured CoM velocity x", 0.0, CoM_SPEED),
    _in("com_vy", "m/s", "measured CoM velocity y", 0.0, CoM_SPEED),
    _in("com_vz", "m/s", "measured CoM velocity z (checked finite, unused)", 0.0, CoM_SPEED),
    _in("zmp_x", "m", "measured ZMP x", 0.0, POSITION),
    _in("zmp_y", "m", "measured ZMP y", 0.0, POSITION),
)


def obstacle_inputs(n: int) -> tuple[Port, ...]:
    """The inputs of obstacle ``n`` (1-based): active, centre x, y, size x, y (in this order)."""
    o = f"obstacle{n}_"
    return (
        _in(o + "active", "", f"obstacle {n} detected (its other inputs are ignored when false)", False, None, bool),
        _in(o + "x", "m", f"obstacle {n} centre x (world frame)", 0.0, POSITION),
        _in(o + "y", "m", f"obstacle {n} centre y (world frame)", 0.0, POSITION),
        _in(o + "size_x", "m", f"obstacle {n} size along x (> 0 when active)", 0.04, OBSTACLE_SIZE),
        _in(o + "size_y", "m", f"obstacle {n} size along y (> 0 when active)", 0.07, OBSTACLE_SIZE),
    )


OBSTACLE_INPUTS: tuple[tuple[Port, ...], ...] = tuple(obstacle_inputs(n) for n in range(1, N_OBSTACLES + 1))
INPUTS: tuple[Port, ...] = STATE_INPUTS + tuple(p for ob in OBSTACLE_INPUTS for p in ob)


def _out(name: str, t: type, unit: str, description: str) -> Port:
    return Port(name, "output", t, unit, description)


def _axes(prefix: str, unit: str, what: str, axes: str) -> tuple[Port, ...]:
    return tuple(_out(f"{prefix}{a}", float, unit, f"{what} {a[-1]} [{unit}]") for a in axes.split())


def _code(name: str, what: str) -> Port:
    return _out(name, int, "", f"{what}: {code_list(CODES[name])}")


#: The outputs, in groups computed together (each group is one function of the last MPC
#: iteration, in nonconvex_ismpc_fmu_outputs.CALCS under the group's name)
OUTPUT_GROUPS: tuple[tuple[str, tuple[Port, ...]], ...] = (
    ("com_reference",
     _axes("com_ref_", "m", "CoM position reference at t+h,", "x y z")
     + _axes("com_ref_", "m/s", "CoM velocity reference at t+h,", "vx vy vz")
     + _axes("com_ref_", "m/s2", "CoM acceleration reference at t+h (LIP: eta^2 (c - z)),", "ax ay az")),
    ("zmp_reference",
     _axes("zmp_ref_", "m", "ZMP reference at t+h,", "x y")
     + _axes("zmp_ref_", "m/s", "ZMP velocity (the MPC input, constant over the last sample),", "vx vy")),
    ("foot_references", tuple(
        p for f, side in (("l", "left"), ("r", "right")) for p in (
            _axes(f"{f}foot_ref_", "m", f"{side} sole position reference at t+h,", "x y z")
            + (_out(f"{f}foot_ref_yaw", float, "rad",
                    f"{side} sole yaw reference at t+h [rad] (0: orientations not supported yet)"),)
            + _axes(f"{f}foot_ref_", "m/s", f"{side} sole velocity reference at t+h,", "vx vy vz")))),
    ("gait_phase", (
        _code("support_foot", "support (stance) foot of the running step"),
        _code("phase", "gait phase at t"),
        _out("step_index", int, "", "1-based number of the running step (0 before the first doStep, n_steps "
             "after the plan)"),
    )),
    ("next_footstep", _axes("next_footstep_", "m", "first predicted footstep (feet-reference midpoint when none "
                            "is left),", "x y")),
    ("dcm", _axes("dcm_", "m", "measured DCM x_u = x_c + xdot_c / eta (input of the feasibility check),", "x y")),
    ("region_selection", (
        _out("region_count", int, "", "number of first-footstep sub-regions considered"),
        _out("feasible_count", int, "", "number of feasible sub-regions (DCM inside F^k)"),
        _out("selected_region", int, "", "selected sub-region, 1-based (0: none feasible, fallback QP)"),
        _code("selected_region_kind", "kind of the selected sub-region"),
    )),
    ("feasibility", (
        _out("feas_xu_min", float, "m", "F^k of the sub-region in the QP (selected, or least infeasible): x_u lower "
             "bound [m]"),
        _out("feas_xu_max", float, "m", "F^k of the sub-region in the QP: x_u upper bound [m]"),
        _out("feas_yu_min", float, "m", "F^k of the sub-region in the QP: y_u lower bound [m]"),
        _out("feas_yu_max", float, "m", "F^k of the sub-region in the QP: y_u upper bound [m]"),
        _out("feas_margin", float, "m", "signed distance of the DCM to the boundary of that F^k, > 0 inside [m]"),
    )),
    ("qp_status", (_code("qp_status", "QP status (infeasible: a fallback QP in use, see fallback_qp)"),)),
    ("fallback", (
        _code("fallback_qp", "QP that gave the references"),
        _out("zmp_box_growth_x", float, "m", "growth of the ZMP box half width x in the fallback QP [m] (0: the "
             "paper's box)"),
        _out("zmp_box_growth_y", float, "m", "growth of the ZMP box half width y in the fallback QP [m]"),
        _code("used_region_kind", "kind of the sub-region in the QP (selected, or the least infeasible in a "
              "fallback)"),
    )),
    ("step_timing", (
        _out("touchdown_time", float, "s", "touch-down of the running step (after the plan: of the last one), "
             "as adapted by the step-timing adaptation or as planned [s]"),
        _out("timing_adapted", int, "", "1 when the running step's single support was shortened "
             "(timing_adaptation), 0 otherwise"),
    )),
    ("solve_time", (_out("solve_time", float, "s", "wall time of the MPC iterations of the last doStep [s] (not "
                         "reproducible)"),)),
)
OUTPUTS: tuple[Port, ...] = tuple(p for _, group in OUTPUT_GROUPS for p in group)

#: Every variable, in the order of their value references
VARIABLES: tuple[Port, ...] = PARAMETERS + INPUTS + OUTPUTS
PORTS: dict[str, Port] = {p.name: p for p in VARIABLES}

#: Units used by the interface (FMI 2.0 ``UnitDefinitions``): name -> SI base-unit exponents.
UNITS: dict[str, dict[str, str]] = {
    "m": {"m": "1"},
    "m/s": {"m": "1", "s": "-1"},
    "m/s2": {"m": "1", "s": "-2"},
    "s": {"s": "1"},
    "rad": {"rad": "1"},
    "1": {},
}


_ISMPC_PORTS = tuple(p for p in PARAMETERS if p.ismpc)


def ismpc_values(values: Mapping[str, Any]) -> dict[str, Any]:
    """The ISMPCParams fields among FMU parameter ``values``, converted to their types (a field
    missing from ``values``: the library's default). ``ISMPCParams(**ismpc_values(p))`` is the
    FMU's conversion; a host that needs the same ISMPCParams calls it too."""
    return {p.name: p.type(values[p.name]) if p.name in values else p.start for p in _ISMPC_PORTS}


def _check_ports() -> None:
    """Unique names, units declared, ranges only on numbers: run at import, so that build_fmu.py
    fails rather than the FMU."""
    if len(PORTS) != len(VARIABLES):
        raise ImportError("nonconvex_ismpc_fmu_ports: a variable name is declared twice")
    for p in VARIABLES:
        if (p.type is float) != (p.unit in UNITS) or (p.type is not float and p.unit):
            raise ImportError(f"nonconvex_ismpc_fmu_ports: {p.name}: unit {p.unit!r} does not fit a {p.type.__name__}")
        if p.range is not None and p.type not in (float, int):
            raise ImportError(f"nonconvex_ismpc_fmu_ports: {p.name}: a range on a {p.type.__name__}")


_check_ports()
