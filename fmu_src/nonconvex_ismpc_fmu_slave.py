"""The non-convex IS-MPC gait generator as an FMI 2.0 co-simulation slave (pythonfmu 0.7).

This module is copied into the FMU's ``resources/`` next to a renamed copy of
the library, ``nonconvex_ismpc_core`` (see ``build_fmu.py``): both names are
product-unique, so several Python FMUs (and the host's own ``ismpc_core``) can
share one interpreter. All the math lives in the library; this file only maps
FMI variables to :class:`ISMPC` calls. The interface table is docs/fmu.md.

Error handling and pythonfmu 0.7 (its C++ wrapper, PySlaveInstance.cpp and
fmi2.cpp): a Python exception escaping any FMI callback becomes ``fmi2Fatal``
(``handle_py_exception`` always throws its ``fatal_error``), and ``do_step``
returning ``False`` becomes ``fmi2Discard``; no Python outcome becomes
``fmi2Error``. So a rejected ``doStep`` returns ``fmi2Discard`` with a log
message naming the variable, and only what leaves the instance unusable
(an invalid parameter set at ``fmi2ExitInitializationMode``, a state that
``fmi2SetFMUstate`` cannot use) raises, through :meth:`NonConvexISMPC._fail`,
after logging why. Messages reach the host only with ``loggingOn = fmi2True``.
The serialized state is :mod:`nonconvex_ismpc_fmu_state` (no pickle), the
range limits and the plan file reader :mod:`nonconvex_ismpc_fmu_inputs`.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import operator
import time
from dataclasses import dataclass
from typing import Any, Callable, NoReturn
from xml.etree.ElementTree import Element, SubElement

import daqp  # noqa: F401  (the default QP solver; imported here so that a host without it fails at instantiation)
import numpy as np  # noqa: F401  (likewise)
from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

import nonconvex_ismpc_fmu_state as state_format
from nonconvex_ismpc_fmu_outputs import OUTPUT_INDEX, OUTPUT_KINDS, OUTPUT_NAMES, StepResult, first_non_finite, outputs_of, rest_outputs
from nonconvex_ismpc_core import ISMPC, FootstepPlan, ISMPCParams, Obstacle
from nonconvex_ismpc_core.controller import ControllerState
from nonconvex_ismpc_fmu_inputs import InputError, check_inputs, check_obstacle, check_parameters, read_plan_file
import nonconvex_ismpc_fmu_ports as ports
from nonconvex_ismpc_fmu_ports import (INPUTS, OBSTACLE_INPUTS, OUTPUTS, PARAMETERS, STATE_INPUTS, UNITS, Port,
                                       QPStatus)

#: Longest communication step, in MPC samples (a huge step size would block the host for hours).
MAX_SUBSTEPS = 10_000

# ---------------------------------------------------------------------------
# Interface declarations
# ---------------------------------------------------------------------------
class RealWithUnit(Real):
    """pythonfmu ``Real`` that also writes the ``unit`` attribute."""

    def __init__(self, name: str, unit: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self) -> Element:
        node = super().to_xml()
        real = node.find("Real")
        if self.start is not None:  # shortest round-trip form (pythonfmu writes %.16g: 0.07000000000000001)
            real.set("start", repr(float(self.start)))
        real.set("unit", self.unit)
        return node


# ---------------------------------------------------------------------------
# Context: everything that changes during a run (the FMU state)
# ---------------------------------------------------------------------------
@dataclass
class Context:
    parameters: dict[str, Any]
    inputs: dict[str, Any]
    outputs: list[float | int]  # in OUTPUT_NAMES order
    footsteps: list[tuple[float, float, str]] | None = None  # parsed plan_file (None: straight walk)
    feet: tuple[tuple[float, float], tuple[float, float]] | None = None  # initial (left, right) [m]
    start_time: float = 0.0  # [s] from fmi2SetupExperiment
    k: int = 0  # MPC iterations done since the start
    initialized: bool = False
    error: str | None = None  # set when the instance cannot step any more (until fmi2Reset)
    qp_status: int = 0  # last reported, to log changes only


# ---------------------------------------------------------------------------
# Pure functions: parameters -> library objects, inputs -> MPC arguments, MPC output -> outputs
# ---------------------------------------------------------------------------
def ismpc_params(p: dict[str, Any]) -> ISMPCParams:
    """ISMPCParams from the FMU parameters (its ValueError names the field = the FMU parameter)."""
    return ISMPCParams(**ports.ismpc_values(p))


def initial_feet(p: dict[str, Any]) -> tuple[tuple[float, float], tuple[float, float]]:
    feet = []
    for foot in ("left", "right"):
        xy = []
        for axis in ("x", "y"):
            name = f"initial_{foot}_foot_{axis}"
            v = float(p[name])
            if not math.isfinite(v):
                raise InputError(f"{name}: must be finite [m], got {v!r}")
            xy.append(v)
        feet.append((xy[0], xy[1]))
    return feet[0], feet[1]


def footstep_plan(
    params: ISMPCParams,
    p: dict[str, Any],
    footsteps: list[tuple[float, float, str]] | None,
    feet: tuple[tuple[float, float], tuple[float, float]],
) -> FootstepPlan:
    if footsteps is None:
        return FootstepPlan.from_walk(
            params, float(p["stride_x"]), float(p["stride_y"]), int(p["n_steps"]),
            "right" if p["first_swing_right"] else "left", feet[0], feet[1],
        )
    try:
        return FootstepPlan.from_footsteps(params, footsteps, feet[0], feet[1])
    except ValueError as exc:
        raise InputError(f"plan_file: {exc}") from None


def build_controller(
    p: dict[str, Any],
    footsteps: list[tuple[float, float, str]] | None,
    feet: tuple[tuple[float, float], tuple[float, float]],
) -> ISMPC:
    """The gait generator for a parameter set (raises ValueError naming the variable)."""
    check_parameters(p)  # first: beyond the limits, building could overflow or never return
    params = ismpc_params(p)
    solver = str(p["qp_solver"])
    if solver != "daqp":
        try:
            import qpsolvers
        except ImportError:
            raise InputError(f"qp_solver: {solver!r} needs the qpsolvers package, which is not installed") from None
        if solver not in qpsolvers.available_solvers:
            raise InputError(f"qp_solver: {solver!r} is not installed (available: daqp, {qpsolvers.available_solvers})")
    plan = footstep_plan(params, p, footsteps, feet)
    mode = "nonconvex" if p["nonconvex"] else "standard"
    return ISMPC(params, plan, mode=mode, solver=solver, crossing=bool(p["crossing_regions"]))


def substeps(h: float, delta: float) -> int | None:
    """Number of MPC samples in a communication step; None unless a positive integer multiple
    of ``delta`` of at most MAX_SUBSTEPS samples."""
    if not (math.isfinite(h) and 0.0 < h <= (MAX_SUBSTEPS + 0.5) * delta):
        return None
    n = h / delta
    m = round(n)
    return m if m >= 1 and abs(n - m) <= 1e-6 * n else None


def obstacles(inputs: dict[str, Any]) -> list[Obstacle]:
    """The active obstacles (inactive ones are ignored whatever their values)."""
    out = []
    for active, *geometry in OBSTACLE_INPUTS:
        if inputs[active.name]:
            x, y, sx, sy = check_obstacle(inputs, active.name, geometry)
            out.append(Obstacle(center=(x, y), size=(sx, sy)))
    return out


# ---------------------------------------------------------------------------
# The system
# ---------------------------------------------------------------------------
class NonConvexISMPC(Fmi2Slave):
    """Non-convex IS-MPC humanoid gait generator (one MPC iteration per sampling_time).

    The variables are declared from :mod:`nonconvex_ismpc_fmu_ports` (``PARAMETERS``:
    the ISMPCParams fields, the mode, the plan, the initial feet; ``INPUTS``: the measured
    CoM and ZMP, four obstacles; ``OUTPUTS``: the references for t + h and the diagnostics of
    the last iteration); the tables are docs/fmu.md and the FMU's documentation/index.html.

    A ``doStep(t, h)`` with ``h = m * sampling_time`` runs ``m`` MPC iterations:
    the first from the inputs present at ``t``, the next ones from the previous
    iteration's references (the MPC's own LIP prediction); the outputs are the
    references for ``t + h``.
    """

    author = "nonconvex-ismpc project"
    description = ports.DESCRIPTION
    version = ports.VERSION
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=14.0, step_size=0.01)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        d = ISMPCParams()
        self._ctx = Context(parameters={}, inputs={}, outputs=[])
        self._mpc: ISMPC | None = None
        self._terminated = False  # lifecycle, not model state: not part of the FMU state
        self._getters: dict[type, dict[int, Callable[[], Any]]] = {}
        self._setters: dict[type, dict[int, Callable[[Any], Any]]] = {}
        #: value reference -> index in the outputs (``Context.outputs``) of each output variable
        self._output_index: dict[int, int] = {}
        #: tuple of value references -> ``operator.itemgetter`` of their outputs (None: not all outputs)
        self._output_reads: dict[tuple[int, ...], Callable[[list[Any]], tuple[Any, ...]] | None] = {}

        for port in PARAMETERS:  # fixed: read once, at fmi2ExitInitializationMode
            self._declare_parameter(port)
        for port in INPUTS:  # the measured state at the communication point, the obstacles
            self._declare_input(port)
        for port in OUTPUTS:  # references for t + h and diagnostics of the last iteration
            self._declare_output(port)
        p = self._ctx.parameters
        self._ctx.outputs = rest_outputs(d, footstep_plan(d, p, None, initial_feet(p)))

    # -- declarations --------------------------------------------------------
    def _variable(self, port: Port, **kwargs: Any) -> Any:
        cls = {bool: Boolean, int: Integer, str: String}
        if port.type is float:
            return RealWithUnit(port.name, port.unit, description=port.description, **kwargs)
        return cls[port.type](port.name, description=port.description, **kwargs)

    def _declare_parameter(self, port: Port) -> None:
        self._ctx.parameters[port.name] = port.type(port.start)
        self.register_variable(self._variable(
            port, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            getter=lambda n=port.name: self._ctx.parameters[n],
            setter=lambda v, n=port.name: self._set_parameter(n, v),
        ), nested=False)

    def _declare_input(self, port: Port) -> None:
        self._ctx.inputs[port.name] = port.type(port.start)
        variability = Fmi2Variability.continuous if port.type is float else Fmi2Variability.discrete
        self.register_variable(self._variable(
            port, causality=Fmi2Causality.input, variability=variability,
            getter=lambda n=port.name: self._ctx.inputs[n],
            setter=lambda v, n=port.name: self._ctx.inputs.__setitem__(n, v),
        ), nested=False)

    def _declare_output(self, port: Port) -> None:
        variability = Fmi2Variability.continuous if port.type is float else Fmi2Variability.discrete
        var = self._variable(
            port, causality=Fmi2Causality.output, variability=variability, initial=Fmi2Initial.exact,
            getter=lambda i=OUTPUT_INDEX[port.name]: self._ctx.outputs[i],
            setter=lambda v, n=port.name: self._reject(f"{n}: is an output and cannot be set", Fmi2Status.error),
        )
        self.register_variable(var, nested=False)
        self._output_index[var.value_reference] = OUTPUT_INDEX[port.name]

    def register_variable(self, var: Any, nested: bool = True) -> None:
        super().register_variable(var, nested)
        kind = {Real: float, RealWithUnit: float, Integer: int, Boolean: bool, String: str}[type(var)]
        self._getters.setdefault(kind, {})[var.value_reference] = var.getter
        self._setters.setdefault(kind, {})[var.value_reference] = var.setter

    # Fast paths of pythonfmu's getters and of its Real setter (same results; a value reference of
    # another type raises KeyError instead of TypeError, which pythonfmu reports as fmi2Fatal
    # either way).
    def get_real(self, vrs: list[int]) -> list[float]:
        read = self._output_read(vrs, float)
        if read is not None:
            return list(read(self._ctx.outputs))
        g = self._getters[float]
        return [g[vr]() for vr in vrs]

    def get_integer(self, vrs: list[int]) -> list[int]:
        read = self._output_read(vrs, int)
        if read is not None:
            return list(read(self._ctx.outputs))
        g = self._getters[int]
        return [g[vr]() for vr in vrs]

    def _output_read(self, vrs: list[int], kind: type) -> Callable[[list[Any]], tuple[Any, ...]] | None:
        """For a list of output value references of type ``kind`` (a host reads the same list every
        step), the ``itemgetter`` of their values in ``Context.outputs``: the getters' values in one C
        call instead of a lambda call per variable. None when a value reference is not such an output
        (the getters then answer, or raise for a wrong type as before)."""
        key = tuple(vrs)
        try:
            return self._output_reads[key]
        except KeyError:
            pass
        index, getters = self._output_index, self._getters.get(kind, {})
        read = None
        if len(key) >= 2 and all(vr in index and vr in getters for vr in key):  # (1: itemgetter gives no tuple)
            read = operator.itemgetter(*(index[vr] for vr in key))
        if len(self._output_reads) >= 64:  # bounded: a host that reads ever other lists
            self._output_reads.clear()
        self._output_reads[key] = read
        return read

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        s = self._setters[float]
        for vr, value in zip(vrs, values):
            s[vr](value)

    def _set_parameter(self, name: str, value: Any) -> None:
        if self._ctx.initialized:
            self._reject(f"{name}: parameters are fixed after initialization (value ignored; use fmi2Reset)",
                         Fmi2Status.warning)
            return
        self._ctx.parameters[name] = value

    def _reject(self, message: str, status: Fmi2Status = Fmi2Status.error) -> bool:
        self.log(message, status)
        return False

    def to_xml(self, model_options: dict[str, str] = {}) -> Element:  # noqa: B006 (pythonfmu's signature)
        """The model description, plus the unit definitions pythonfmu does not write."""
        root = super().to_xml(model_options)
        units = Element("UnitDefinitions")
        for name, exponents in UNITS.items():
            SubElement(SubElement(units, "Unit", {"name": name}), "BaseUnit", exponents)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
        return root

    # -- FMI life cycle ----------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time: float | None = None, tolerance: float | None = None) -> None:
        self._ctx.start_time = float(start_time)

    def exit_initialization_mode(self) -> None:
        ctx = self._ctx
        try:
            if not math.isfinite(ctx.start_time):
                raise InputError(f"startTime: fmi2SetupExperiment's startTime must be finite, got {ctx.start_time!r}")
            check_parameters(ctx.parameters)  # before reading plan_file
            feet = initial_feet(ctx.parameters)
            footsteps = None
            if ctx.parameters["plan_file"]:
                footsteps, feet = read_plan_file(str(ctx.parameters["plan_file"]), feet)
            mpc = build_controller(ctx.parameters, footsteps, feet)
        except ValueError as exc:  # ISMPCParams / FootstepPlan / InputError: the message names the variable
            ctx.error = f"initialization failed: {exc}"
        except Exception as exc:  # e.g. MemoryError: still say which call failed
            ctx.error = f"initialization failed: {type(exc).__name__}: {exc}"
        else:
            self._mpc = mpc
            ctx.footsteps, ctx.feet = footsteps, feet
            ctx.outputs = rest_outputs(mpc.params, mpc.plan)
            ctx.initialized = True
        if ctx.error:  # every later doStep is discarded with the same message (a host may ignore statuses)
            self._fail(ctx.error + " (fix it, then fmi2Reset or a new instance)")

    def terminate(self) -> None:
        self._terminated = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            return self._do_step(current_time, step_size)
        except Exception as exc:  # an exception would become fmi2Fatal: report and stop stepping instead
            self._ctx.error = f"doStep: internal error {type(exc).__name__}: {exc}"
            return self._reject(self._ctx.error + " (the instance needs fmi2Reset)")

    def _do_step(self, current_time: float, step_size: float) -> bool:
        ctx, mpc = self._ctx, self._mpc
        if self._terminated:
            return self._reject("doStep: called after fmi2Terminate (step rejected, state unchanged; "
                                "fmi2Reset to run again)")
        if ctx.error:
            return self._reject(ctx.error)
        if mpc is None:
            return self._reject("doStep: called before fmi2ExitInitializationMode")
        delta = mpc.params.sampling_time
        m = substeps(step_size, delta)
        if m is None:
            return self._reject(
                f"doStep: communicationStepSize={step_size!r} s is not a positive integer multiple of "
                f"sampling_time={delta!r} s (at most {MAX_SUBSTEPS} samples; step rejected, state unchanged)")
        expected = ctx.start_time + ctx.k * delta
        if not abs(current_time - expected) <= 1e-6 * delta + 1e-12 * abs(expected):  # NaN: rejected
            return self._reject(
                f"doStep: currentCommunicationPoint={current_time!r} s does not match the FMU time "
                f"{expected!r} s (step rejected, state unchanged)")
        try:
            s = check_inputs(ctx.inputs, STATE_INPUTS)
            obs = obstacles(ctx.inputs)
        except InputError as exc:
            return self._reject(str(exc), Fmi2Status.discard)
        com, vel, zmp = s[0:3], s[3:6], s[6:8]
        t0 = time.perf_counter()
        for _ in range(m):
            out = mpc.step(com, vel, zmp, obs)
            com, vel, zmp = out.com_pos_ref, out.com_vel_ref, out.zmp_ref
        outputs = outputs_of(StepResult(out, time.perf_counter() - t0))
        bad = first_non_finite(outputs)
        if bad is not None:
            ctx.error = f"doStep: output {bad} is not finite at t={current_time!r} s"
            return self._reject(ctx.error + " (the instance needs fmi2Reset)")
        ctx.outputs = outputs
        ctx.k += m
        status = outputs[OUTPUT_INDEX["qp_status"]]
        if status != ctx.qp_status:
            ctx.qp_status = status
            word = {QPStatus.optimal: "optimal again", QPStatus.infeasible: "infeasible: a fallback QP is in use "
                    "(fallback_qp)", QPStatus.failed: "solver failure"}[QPStatus(status)]
            self.log(f"qp_status: {status} ({word}) at t={current_time + step_size:.6g} s",
                     Fmi2Status.ok if status == QPStatus.optimal else Fmi2Status.warning)
        return True

    def log(self, msg: str, status: Fmi2Status = Fmi2Status.ok, category: str | None = None, debug: Any = None) -> None:
        # pythonfmu's wrapper encodes messages as strict UTF-8 and dereferences the result unchecked:
        # a lone surrogate (e.g. from an undecodable file name) would crash the host
        super().log(msg.encode("utf-8", "backslashreplace").decode("utf-8"), status, category)

    def _fail(self, message: str) -> NoReturn:
        """Log ``message`` (status error) and raise, which pythonfmu 0.7 reports as fmi2Fatal: the
        only non-OK status a Python slave can give outside doStep.

        On an exception the wrapper releases its references to this instance, its class and its
        log queue (``cleanPyObject`` in ``handle_py_exception``) and releases them again in
        fmi2FreeInstance; after five failed instances the class was freed and the host crashed
        (SIGSEGV, measured). One extra reference to each balances that. Should a later pythonfmu
        not release twice, the cost is one leaked instance per failure."""
        self.log(message, Fmi2Status.error)
        for obj in (self, type(self), self.log_queue):
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
        raise RuntimeError(message)

    # -- FMU state (format: nonconvex_ismpc_fmu_state; docs/fmu.md) ------------
    def _get_fmu_state(self) -> dict[str, Any]:
        c = self._ctx
        return {
            "context": {
                "parameters": dict(c.parameters), "inputs": dict(c.inputs), "outputs": list(c.outputs),
                "footsteps": None if c.footsteps is None else [[float(x), float(y), f] for x, y, f in c.footsteps],
                "feet": None if c.feet is None else [[float(v) for v in xy] for xy in c.feet],
                "start_time": float(c.start_time), "k": int(c.k), "initialized": bool(c.initialized),
                "error": c.error, "qp_status": int(c.qp_status),
            },
            "controller": None if self._mpc is None else state_format.controller_snapshot(self._mpc.state),
        }

    def _set_fmu_state(self, state: Any) -> None:
        if isinstance(state, state_format.Rejected):
            self._fail(f"fmi2SetFMUstate: fmi2DeSerializeFMUstate rejected the bytes: {state.reason} "
                       "(state unchanged)")
        try:
            ctx, mpc, controller = self._restorable(state)
        except ValueError as exc:  # StateError, InputError, ISMPCParams: the message says what
            self._fail(f"fmi2SetFMUstate: not a usable state of this FMU: {exc} (state unchanged)")
        except Exception as exc:
            self._fail(f"fmi2SetFMUstate: cannot restore ({type(exc).__name__}: {exc}); state unchanged")
        if mpc is not None:
            mpc.set_state(controller)  # the last step: nothing above changed this instance
        self._ctx, self._mpc = ctx, mpc

    def _restorable(self, snap: dict[str, Any]) -> tuple[Context, ISMPC | None, ControllerState | None]:
        """Context, controller and its state from a checked snapshot, validated against this
        instance's variables (raises ValueError); nothing of the instance is changed."""
        c, old = snap["context"], self._ctx
        for what, saved, now in (("parameter", c["parameters"], old.parameters), ("input", c["inputs"], old.inputs)):
            if set(saved) != set(now):
                raise state_format.StateError(f"the {what}s are not this FMU's ({sorted(set(saved) ^ set(now))[:5]})")
            for name, v in saved.items():
                if type(v) is not type(now[name]):
                    raise state_format.StateError(
                        f"{what} {name}: a {type(v).__name__}, not a {type(now[name]).__name__}")
        outputs = c["outputs"]
        if len(outputs) != len(OUTPUT_NAMES) or any(type(v) is not k for v, k in zip(outputs, OUTPUT_KINDS)):
            raise state_format.StateError(f"the outputs are not this FMU's {len(OUTPUT_NAMES)} outputs of their types")
        bad = first_non_finite(outputs)
        if bad is not None:  # the outputs of an fmi2OK are finite: a restored state keeps that
            raise state_format.StateError(f"output {bad} is not finite")
        ctx = Context(
            parameters=dict(c["parameters"]), inputs=dict(c["inputs"]), outputs=list(outputs),
            footsteps=None if c["footsteps"] is None else [(x, y, f) for x, y, f in c["footsteps"]],
            feet=None if c["feet"] is None else (tuple(c["feet"][0]), tuple(c["feet"][1])),
            start_time=c["start_time"], k=c["k"], initialized=c["initialized"], error=c["error"],
            qp_status=c["qp_status"])
        saved = snap["controller"]
        if (saved is None) != (not ctx.initialized) or (saved is not None and saved["k"] != ctx.k):
            raise state_format.StateError("the controller does not match the context (initialized, k)")
        if saved is None:
            return ctx, None, None
        if (self._mpc is not None and old.initialized and ctx.parameters == old.parameters
                and ctx.footsteps == old.footsteps and ctx.feet == old.feet):
            mpc = self._mpc
        else:
            if ctx.feet is None:
                raise state_format.StateError("an initialized state without its initial feet")
            mpc = build_controller(ctx.parameters, ctx.footsteps, ctx.feet)
        controller = state_format.controller_state(saved)
        if controller.landed.shape != mpc.state.landed.shape:
            raise state_format.StateError(f"controller.landed has shape {controller.landed.shape}, the plan "
                                          f"needs {mpc.state.landed.shape}")
        return ctx, mpc, controller

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        try:
            return state_format.encode(state)
        except Exception as exc:  # raising here would release the instance's references (see _fail)
            return f"NCISMPC-FMUSTATE encoding failed: {type(exc).__name__}: {exc}".encode("ascii", "replace")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> Any:
        # Never raises (no instance here whose released references _fail could balance): a
        # rejection is reported, with an error status, by the fmi2SetFMUstate that uses it.
        try:
            return state_format.decode(data)
        except Exception as exc:  # StateError names the problem; anything else is a bug of the checks
            reason = str(exc) if isinstance(exc, state_format.StateError) else f"{type(exc).__name__}: {exc}"
            return state_format.Rejected(reason)


def check_state_format() -> None:
    """The state format lists every field of the context (see nonconvex_ismpc_fmu_state, which
    checks ControllerState's): run at import, so that build_fmu.py fails rather than the FMU."""
    have = tuple(f.name for f in dataclasses.fields(Context))
    if have != state_format.CONTEXT_FIELDS:
        raise ImportError(f"Context fields {list(have)} differ from the FMU state format's "
                          f"{list(state_format.CONTEXT_FIELDS)}: update nonconvex_ismpc_fmu_state (and its LAYOUT)")


check_state_format()
