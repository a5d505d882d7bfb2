"""Scenario files (TOML) for the co-simulation, validated with the offending key's name.

Format (all units SI)::

    name = "push_recovery"          # optional, defaults to the file stem
    duration = 14.0                 # s
    mode = "nonconvex"              # or "standard"; the CLI's --mode overrides it

    [walk]                          # a straight walk ...
    stride_x = 0.2                  # m
    stride_y = 0.0                  # m
    n_steps = 12
    first_swing = "left"            # "left" | "right"
    # ... or an explicit plan instead of stride_x/stride_y/n_steps/first_swing:
    # footsteps = [[0.2, 0.1, "left"], [0.4, -0.1, "right"]]      # x [m], y [m], foot

    [[push]]                        # any number of pushes
    time = 4.0                      # s, or a gait-relative instant:
    # at_step = 4                   #   step N (1 = the first step, taken by first_swing)
    # phase = "single"              #   "single" | "double"
    # offset = 0.0                  #   s from the start of that phase of step N
    force = [100.0, 135.0, 0.0]     # N, world frame
    duration = 0.1                  # s
    body = "torso"                  # optional

    [[obstacle]]                    # boxes on the ground, detected by the gait generator
    center = [0.8, -0.1]            # m, world frame, or relative to a planned footstep:
    # at_footstep = 4               #   the candidate footstep of step N (where the plan puts a foot)
    # offset = [0.0, 0.0]           #   m from that footstep
    size = [0.04, 0.07, 0.01]       # m

    [params]                        # any FMU parameter (docs/fmu.md), e.g.
    com_height = 0.72
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from fmu_src import nonconvex_ismpc_fmu_ports as ports
from fmu_src.nonconvex_ismpc_fmu_ports import Port
from ismpc_core import FootstepPlan, ISMPCParams

from . import CONTROLLERS

#: the FMU parameters a scenario's [params] may set: the FMU's interface (docs/fmu.md, Variables)
FMU_PARAMETERS: dict[str, Port] = {p.name: p for p in ports.PARAMETERS}
#: set through the scenario's mode and [walk] (and the plant's feet), not [params]
_NOT_IN_PARAMS = ("nonconvex", "stride_x", "stride_y", "n_steps", "first_swing_right", "plan_file")


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the key."""


@dataclass(frozen=True)
class Push:
    time: float  # s
    force: tuple[float, float, float]  # N
    duration: float  # s
    body: str = "torso"


@dataclass(frozen=True)
class ObstacleBox:
    size: tuple[float, float, float]  # m
    center: tuple[float, float] | None = None  # m, world frame
    at_footstep: int | None = None  # or: relative to the candidate footstep of step N ...
    offset: tuple[float, float] = (0.0, 0.0)  # ... by this offset [m]

    def resolved_center(self, plan: FootstepPlan) -> tuple[float, float]:
        if self.center is not None:
            return self.center
        n = self.at_footstep
        if n is None or not 1 <= n <= plan.n_steps:
            raise ScenarioError(f"obstacle.at_footstep: must be in 1..{plan.n_steps}, got {n!r}")
        tx, ty = plan.steps[n - 1].target
        return (tx + self.offset[0], ty + self.offset[1])


@dataclass(frozen=True)
class Scenario:
    name: str
    duration: float
    mode: str
    stride_x: float = 0.2
    stride_y: float = 0.0
    n_steps: int = 12
    first_swing: str = "left"
    footsteps: tuple[tuple[float, float, str], ...] | None = None
    pushes: tuple[Push, ...] = ()
    obstacles: tuple[ObstacleBox, ...] = ()
    params: dict[str, Any] = field(default_factory=dict)
    #: plant settings ([plant] table): ``controller`` ("torque" or "velocity"), ``qp_every``
    #: (DART steps per QP of the torque controller)
    plant: dict[str, Any] = field(default_factory=dict)

    def with_mode(self, mode: str | None) -> "Scenario":
        if mode is None:
            return self
        _check_mode("--mode", mode)
        return Scenario(**{**self.__dict__, "mode": mode})

    def with_pushes_scaled(self, s: float, body: str | None = None) -> "Scenario":
        """Every push force times ``s`` (same timing), optionally applied to ``body``."""
        pushes = tuple(Push(p.time, tuple(s * f for f in p.force), p.duration, body or p.body) for p in self.pushes)
        return Scenario(**{**self.__dict__, "pushes": pushes})

    def with_settings(self, params: dict[str, Any] | None = None, plant: dict[str, Any] | None = None) -> "Scenario":
        """More ``[params]`` / ``[plant]`` entries (not validated here: the FMU and PlantConfig check them)."""
        return Scenario(**{**self.__dict__, "params": {**self.params, **(params or {})},
                           "plant": {**self.plant, **(plant or {})}})

    def ismpc_params(self) -> ISMPCParams:
        """The gait generator's parameters implied by ``[params]`` (the FMU's conversion)."""
        return ISMPCParams(**ports.ismpc_values(self.params))

    def plan(self, params: ISMPCParams, left_foot, right_foot) -> FootstepPlan:
        if self.footsteps is not None:
            return FootstepPlan.from_footsteps(params, self.footsteps, left_foot, right_foot)
        return FootstepPlan.from_walk(params, self.stride_x, self.stride_y, self.n_steps, self.first_swing,
                                      left_foot, right_foot)


# -- parsing helpers -----------------------------------------------------------------------
def _num(key: str, v: Any, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"{key}: expected a finite number, got {v!r}")
    if positive and v <= 0:
        raise ScenarioError(f"{key}: must be > 0, got {v!r}")
    if nonneg and v < 0:
        raise ScenarioError(f"{key}: must be >= 0, got {v!r}")
    return float(v)


def _vec(key: str, v: Any, n: int, positive: bool = False) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != n:
        raise ScenarioError(f"{key}: expected a list of {n} numbers, got {v!r}")
    return tuple(_num(f"{key}[{i}]", x, positive=positive) for i, x in enumerate(v))


def _check_keys(where: str, table: dict, allowed: set[str]) -> None:
    for k in table:
        if k not in allowed:
            raise ScenarioError(f"{where}{k}: unknown key (allowed: {', '.join(sorted(allowed))})")


def _check_mode(key: str, mode: Any) -> str:
    if mode not in ("nonconvex", "standard"):
        raise ScenarioError(f"{key}: must be 'nonconvex' or 'standard', got {mode!r}")
    return mode


def _foot(key: str, v: Any) -> str:
    if v not in ("left", "right"):
        raise ScenarioError(f"{key}: must be 'left' or 'right', got {v!r}")
    return v


def _param(key: str, v: Any) -> Any:
    """A [params] value checked against the FMU's parameter of that name: its type and range."""
    port = FMU_PARAMETERS.get(key)
    if port is None:
        raise ScenarioError(f"params.{key}: unknown FMU parameter (see docs/fmu.md, Variables)")
    where = f"params.{key}"
    if port.type is float:
        v = _num(where, v)
    elif port.type is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ScenarioError(f"{where}: expected an integer, got {v!r}")
    elif port.type is bool:
        if not isinstance(v, bool):
            raise ScenarioError(f"{where}: expected true or false, got {v!r}")
    elif not isinstance(v, str):
        raise ScenarioError(f"{where}: expected a string, got {v!r}")
    r = port.range
    if r is not None and not r.lo <= v <= r.hi:
        unit = f" {port.unit}" if port.unit not in ("", "1") else ""
        raise ScenarioError(f"{where}: {v!r}{unit} is outside the FMU's accepted range [{r.lo:g}, {r.hi:g}]{unit} "
                            f"({r.why}; docs/fmu.md, Limits)")
    return v


def _phase_start(plan: FootstepPlan, step: int, phase: str) -> float:
    if not 1 <= step <= plan.n_steps:
        raise ScenarioError(f"push.at_step: must be in 1..{plan.n_steps} (the plan's steps), got {step}")
    s = plan.steps[step - 1]
    return s.t_start if phase == "double" else s.t_ss_start


def parse_scenario(doc: dict, name: str) -> Scenario:
    """Validate a parsed TOML document into a :class:`Scenario`."""
    _check_keys("", doc, {"name", "duration", "mode", "walk", "push", "obstacle", "params", "plant"})
    name = doc.get("name", name)
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"name: expected a non-empty string, got {name!r}")
    if "duration" not in doc:
        raise ScenarioError("duration: missing (simulated time [s])")
    duration = _num("duration", doc["duration"], positive=True)
    mode = _check_mode("mode", doc.get("mode", "nonconvex"))

    plant = doc.get("plant", {})
    if not isinstance(plant, dict):
        raise ScenarioError("plant: expected a table")
    _check_keys("plant.", plant, {"controller", "qp_every"})
    if "controller" in plant and plant["controller"] not in CONTROLLERS:
        raise ScenarioError(f"plant.controller: must be one of {CONTROLLERS}, got {plant['controller']!r}")
    q = plant.get("qp_every", 1)
    if isinstance(q, bool) or not isinstance(q, int) or q < 1:
        raise ScenarioError(f"plant.qp_every: expected an integer >= 1 (DART steps per torque-controller QP), got {q!r}")

    params = doc.get("params", {})
    if not isinstance(params, dict):
        raise ScenarioError("params: expected a table")
    clean_params = {k: _param(k, v) for k, v in params.items()}
    for k in _NOT_IN_PARAMS:
        if k in clean_params:
            raise ScenarioError(f"params.{k}: set it through 'mode' / the [walk] table, not [params]")

    walk = doc.get("walk", {})
    if not isinstance(walk, dict):
        raise ScenarioError("walk: expected a table")
    _check_keys("walk.", walk, {"stride_x", "stride_y", "n_steps", "first_swing", "footsteps"})
    kw: dict[str, Any] = {}
    if "footsteps" in walk:
        for k in ("stride_x", "stride_y", "n_steps"):
            if k in walk:
                raise ScenarioError(f"walk.{k}: not allowed together with walk.footsteps")
        fs = walk["footsteps"]
        if not isinstance(fs, list) or not fs:
            raise ScenarioError("walk.footsteps: expected a non-empty list of [x, y, foot]")
        steps = []
        for i, f in enumerate(fs):
            if not isinstance(f, list) or len(f) != 3:
                raise ScenarioError(f"walk.footsteps[{i}]: expected [x, y, foot], got {f!r}")
            steps.append((_num(f"walk.footsteps[{i}][0]", f[0]), _num(f"walk.footsteps[{i}][1]", f[1]),
                          _foot(f"walk.footsteps[{i}][2]", f[2])))
        kw["footsteps"] = tuple(steps)
        kw["first_swing"] = steps[0][2]
    else:
        if "stride_x" in walk:
            kw["stride_x"] = _num("walk.stride_x", walk["stride_x"])
        if "stride_y" in walk:
            kw["stride_y"] = _num("walk.stride_y", walk["stride_y"])
        if "n_steps" in walk:
            n = walk["n_steps"]
            if isinstance(n, bool) or not isinstance(n, int) or n < 0:
                raise ScenarioError(f"walk.n_steps: expected an integer >= 0, got {n!r}")
            kw["n_steps"] = n
        if "first_swing" in walk:
            kw["first_swing"] = _foot("walk.first_swing", walk["first_swing"])

    obstacles = []
    for i, ob in enumerate(_table_list(doc, "obstacle")):
        key = f"obstacle[{i}]"
        _check_keys(f"{key}.", ob, {"center", "size", "at_footstep", "offset"})
        if "size" not in ob:
            raise ScenarioError(f"{key}.size: missing")
        size = _vec(f"{key}.size", ob["size"], 3, positive=True)
        if ("center" in ob) == ("at_footstep" in ob):
            raise ScenarioError(f"{key}.center: give exactly one of 'center' or 'at_footstep'")
        if "center" in ob:
            if "offset" in ob:
                raise ScenarioError(f"{key}.offset: only with at_footstep")
            obstacles.append(ObstacleBox(size, center=_vec(f"{key}.center", ob["center"], 2)))
        else:
            n = ob["at_footstep"]
            if isinstance(n, bool) or not isinstance(n, int):
                raise ScenarioError(f"{key}.at_footstep: expected an integer, got {n!r}")
            obstacles.append(ObstacleBox(size, at_footstep=n, offset=_vec(f"{key}.offset", ob.get("offset", [0.0, 0.0]), 2)))
    if len(obstacles) > 4:
        raise ScenarioError(f"obstacle: at most 4 (the FMU's obstacle inputs), got {len(obstacles)}")

    sc = Scenario(name=name, duration=duration, mode=mode, obstacles=tuple(obstacles), params=clean_params,
                  plant=dict(plant), **kw)
    try:
        gp = sc.ismpc_params()
    except ValueError as e:
        raise ScenarioError(f"params: {e}") from None
    plan = sc.plan(gp, (0.0, gp.lateral_displacement / 2), (0.0, -gp.lateral_displacement / 2))
    for i, ob in enumerate(obstacles):
        if ob.at_footstep is not None and not 1 <= ob.at_footstep <= plan.n_steps:
            raise ScenarioError(f"obstacle[{i}].at_footstep: must be in 1..{plan.n_steps}, got {ob.at_footstep}")
    pushes = []
    for i, pu in enumerate(_table_list(doc, "push")):
        key = f"push[{i}]"
        _check_keys(f"{key}.", pu, {"time", "at_step", "phase", "offset", "force", "duration", "body"})
        for k in ("force", "duration"):
            if k not in pu:
                raise ScenarioError(f"{key}.{k}: missing")
        if "time" in pu:
            for k in ("at_step", "phase", "offset"):
                if k in pu:
                    raise ScenarioError(f"{key}.{k}: give either 'time' or 'at_step'/'phase'/'offset'")
            t = _num(f"{key}.time", pu["time"], nonneg=True)
        elif "at_step" in pu:
            n = pu["at_step"]
            if isinstance(n, bool) or not isinstance(n, int):
                raise ScenarioError(f"{key}.at_step: expected an integer, got {n!r}")
            ph = pu.get("phase", "single")
            if ph not in ("single", "double"):
                raise ScenarioError(f"{key}.phase: must be 'single' or 'double', got {ph!r}")
            try:
                t = _phase_start(plan, n, ph) + _num(f"{key}.offset", pu.get("offset", 0.0))
            except ScenarioError as e:
                raise ScenarioError(str(e).replace("push.", f"{key}.")) from None
        else:
            raise ScenarioError(f"{key}.time: missing (or give at_step/phase/offset)")
        body = pu.get("body", "torso")
        if not isinstance(body, str) or not body:
            raise ScenarioError(f"{key}.body: expected a body name, got {body!r}")
        pushes.append(Push(t, _vec(f"{key}.force", pu["force"], 3),
                           _num(f"{key}.duration", pu["duration"], positive=True), body))
    return Scenario(**{**sc.__dict__, "pushes": tuple(pushes)})


def _table_list(doc: dict, key: str) -> list[dict]:
    v = doc.get(key, [])
    if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
        raise ScenarioError(f"{key}: expected [[{key}]] tables")
    return v


# -- loading -------------------------------------------------------------------------------
def builtin_names() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("cosim").joinpath("scenarios").iterdir()
                  if p.name.endswith(".toml"))


def load_scenario(name_or_path: str) -> Scenario:
    """A built-in scenario by name, or a TOML file by path."""
    path = Path(name_or_path)
    if name_or_path in builtin_names():
        text = resources.files("cosim").joinpath("scenarios", f"{name_or_path}.toml").read_text()
        stem = name_or_path
    elif path.suffix == ".toml" or path.exists():
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise ScenarioError(f"{name_or_path}: cannot read the scenario file ({e.strerror or e})") from None
        stem = path.stem
    else:
        raise ScenarioError(
            f"{name_or_path}: neither a built-in scenario ({', '.join(builtin_names())}) nor a TOML file")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{name_or_path}: invalid TOML: {e}") from None
    return parse_scenario(doc, stem)
