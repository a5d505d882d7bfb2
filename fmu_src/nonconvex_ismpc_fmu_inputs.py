"""What the NonConvexISMPC FMU accepts: the range checks of parameters and inputs, the plan file.

Shipped in the FMU's ``resources/`` next to the slave (product-unique module name). The ranges
are those of the ports (:mod:`nonconvex_ismpc_fmu_ports`, where they are explained; docs/fmu.md,
*Limits*, is generated from them). Each check raises :class:`InputError` whose message starts
with the variable's name.
"""

from __future__ import annotations

import json
import math
import os
import stat
import urllib.parse
import urllib.request
from pathlib import Path
from typing import Any, Sequence

from nonconvex_ismpc_fmu_ports import (MAX_HORIZON_SAMPLES, MAX_PLAN_FILE_BYTES, MAX_PLAN_STEPS, PARAMETERS, POSITION,
                                       Port)


class InputError(ValueError):
    """An input, parameter or plan file that cannot be used; ``str`` starts with the variable."""


def out_of_range(port: Port, value: Any, context: str = "") -> InputError:
    """The error for ``value`` outside ``port.range``, naming the port, its range and why."""
    r, unit = port.range, f" {port.unit}" if port.unit not in ("", "1") else ""
    return InputError(f"{port.name}: {value!r}{unit} is outside the accepted range [{r.lo:g}, {r.hi:g}]{unit}{context} "
                      f"({r.why}; docs/fmu.md, Limits)")


_RANGED_PARAMETERS = tuple(p for p in PARAMETERS if p.range is not None)


def check_parameters(p: dict[str, Any]) -> None:
    """Range checks of the parameters that ISMPCParams does not bound (before building anything)."""
    for port in _RANGED_PARAMETERS:
        v = port.type(p[port.name])
        if not port.range.lo <= v <= port.range.hi:  # also false for NaN
            raise out_of_range(port, v)
    delta = float(p["sampling_time"])
    for name in ("preview_horizon", "control_horizon"):
        samples = float(p[name]) / delta
        if samples > MAX_HORIZON_SAMPLES + 1e-6:
            raise InputError(
                f"{name}: {float(p[name])!r} s / sampling_time {delta!r} s = {samples:.6g} samples, more than "
                f"the {MAX_HORIZON_SAMPLES} accepted (the QPs would be too large to solve every sample; "
                f"docs/fmu.md, Limits): raise sampling_time or shorten the horizon")


def check_inputs(inputs: dict[str, Any], ports: Sequence[Port]) -> list[float]:
    """The measured quantities of ``ports``, range-checked (which also rejects NaN and infinities)."""
    values = [inputs[p.name] for p in ports]
    for p, v in zip(ports, values):
        if not p.range.lo <= v <= p.range.hi:
            raise out_of_range(p, v, "; step rejected, state unchanged")
    return values


def check_obstacle(inputs: dict[str, Any], active: str, ports: Sequence[Port]) -> tuple[float, ...]:
    """Centre and size ``(x, y, size_x, size_y)`` of an active obstacle, range-checked."""
    values = tuple(inputs[p.name] for p in ports)
    for p, v in zip(ports, values):
        if not p.range.lo <= v <= p.range.hi:
            raise out_of_range(p, v, f" while {active} is true; step rejected, state unchanged")
    for p, v in zip(ports[2:], values[2:]):
        if not v > 0.0:
            raise InputError(f"{p.name}: must be > 0 [m] while {active} is true, got {v!r}; step rejected, "
                             f"state unchanged")
    return values


def _check_position(name: str, v: float) -> None:
    if not POSITION.lo <= v <= POSITION.hi:
        raise InputError(f"{name}: {v!r} m is outside the accepted range [{POSITION.lo:g}, {POSITION.hi:g}] m "
                         f"({POSITION.why}; docs/fmu.md, Limits)")


# ---------------------------------------------------------------------------
# plan_file
# ---------------------------------------------------------------------------
def plan_path(value: str) -> Path:
    if value.startswith("file:"):
        return Path(urllib.request.url2pathname(urllib.parse.urlparse(value).path))
    return Path(value)


def read_bounded(path: Path, limit: int) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes. Opened without blocking, so that a
    FIFO or a device cannot hang the host, and checked on the open descriptor (no race)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except OSError as exc:
        raise InputError(f"plan_file: cannot read {str(path)!r}: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise InputError(f"plan_file: {str(path)!r} is not a regular file (a FIFO, device or folder "
                             f"cannot be a plan)")
        if info.st_size > limit:
            raise InputError(f"plan_file: {str(path)!r} has {info.st_size} bytes, more than the {limit} accepted")
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise InputError(f"plan_file: {str(path)!r} has more than the {limit} bytes accepted")
        return b"".join(chunks)
    except OSError as exc:
        raise InputError(f"plan_file: cannot read {str(path)!r}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def _finite_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def read_plan_file(
    value: str, feet: tuple[tuple[float, float], tuple[float, float]]
) -> tuple[list[tuple[float, float, str]], tuple[tuple[float, float], tuple[float, float]]]:
    """Footsteps ``(x, y, foot)`` and initial feet from a JSON plan file (format: docs/fmu.md)."""
    path = plan_path(value)
    try:
        doc = json.loads(read_bounded(path, MAX_PLAN_FILE_BYTES).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise InputError(f"plan_file: {str(path)!r} is not valid JSON: {exc}") from None
    if isinstance(doc, dict):
        unknown = set(doc) - {"footsteps", "left_foot", "right_foot"}
        if unknown or "footsteps" not in doc:
            raise InputError(
                f"plan_file: an object needs the key 'footsteps' (optional 'left_foot', 'right_foot'), "
                f"got keys {sorted(doc)[:10]}"
            )
        new_feet = []
        for i, foot in enumerate(("left_foot", "right_foot")):
            xy = doc.get(foot, feet[i])
            if not isinstance(xy, (list, tuple)) or len(xy) != 2 or not all(map(_finite_number, xy)):
                raise InputError(f"plan_file: {foot} must be [x, y] with two finite numbers [m], got {xy!r:.200}")
            for v in xy:
                _check_position(f"plan_file: {foot}", float(v))
            new_feet.append((float(xy[0]), float(xy[1])))
        feet = (new_feet[0], new_feet[1])
        doc = doc["footsteps"]
    if not isinstance(doc, list):
        raise InputError("plan_file: expected a JSON list of footsteps or an object with 'footsteps'")
    if len(doc) > MAX_PLAN_STEPS:
        raise InputError(f"plan_file: {len(doc)} footsteps, more than the {MAX_PLAN_STEPS} accepted")
    steps = []
    for i, fs in enumerate(doc, start=1):
        if not isinstance(fs, dict) or not {"x", "y", "foot"} <= set(fs) or set(fs) - {"x", "y", "foot", "yaw"}:
            raise InputError(f"plan_file: footstep {i} must be an object with keys x, y, foot (and optional yaw), "
                             f"got {fs!r:.200}")
        for key in ("x", "y", "yaw"):
            v = fs.get(key, 0.0)
            if not _finite_number(v):
                raise InputError(f"plan_file: footstep {i}: {key} must be a finite number, got {v!r:.100}")
        for key in ("x", "y"):
            _check_position(f"plan_file: footstep {i}: {key}", float(fs[key]))
        if fs.get("yaw", 0.0) != 0:
            raise InputError(f"plan_file: footstep {i}: yaw must be 0 rad (orientations are not supported yet)")
        if fs["foot"] not in ("left", "right"):
            raise InputError(f"plan_file: footstep {i}: foot must be 'left' or 'right', got {fs['foot']!r:.100}")
        steps.append((float(fs["x"]), float(fs["y"]), str(fs["foot"])))
    return steps, feet
