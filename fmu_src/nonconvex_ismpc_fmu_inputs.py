"""What the NonConvexISMPC FMU accepts: range limits of parameters and inputs, the plan file.

Shipped in the FMU's ``resources/`` next to the slave (product-unique module name). Every limit
is physical (a humanoid, a world frame of 1000 km, a 60 s horizon) and far from the defaults; it
exists because beyond it the computation overflows, runs out of memory or never returns (e.g.
``gravity = 1e308`` makes ``com_ref_ax`` infinite, ``sampling_time = 1e-4`` a 25,000-sample QP,
``n_steps = 2**31 - 1`` a plan that is never built). The table in docs/fmu.md (*Limits*) is
:func:`limits_table`, and a test keeps them equal. Each check raises :class:`InputError` whose
message starts with the variable's name.
"""

from __future__ import annotations

import json
import math
import os
import stat
import urllib.parse
import urllib.request
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

#: Samples of the preview horizon (preview_horizon / sampling_time): the QPs have about this many
#: rows; the default is 250.
MAX_HORIZON_SAMPLES = 1000
#: Footsteps of a plan (n_steps, or the footsteps of plan_file): the plan and the horizon model
#: are O(steps) in memory; a 100,000-step walk initializes in about 2 s (2**31 steps never would).
MAX_PLAN_STEPS = 100_000
#: Size of plan_file [bytes] (a 100,000-step plan is about 5 MB of JSON).
MAX_PLAN_FILE_BYTES = 64 * 2**20

WORLD = 1.0e6  # [m] positions (world frame): 1000 km, where doubles still resolve 1e-10 m
STEP = 10.0  # [m] sizes of a foot, a box, a stride
DURATION = 60.0  # [s] horizons and step timing
WEIGHT = 1.0e12  # [-] QP weights (the defaults are 1e4 and 1e8)


class InputError(ValueError):
    """An input, parameter or plan file that cannot be used; ``str`` starts with the variable."""


@dataclass(frozen=True)
class Limit:
    """Accepted closed range ``[lo, hi]`` of a Real variable, its unit and why it is there."""

    lo: float
    hi: float
    unit: str
    why: str

    def check(self, name: str, value: float, context: str = "") -> None:
        if not (self.lo <= value <= self.hi):  # also false for NaN
            raise InputError(f"{name}: {value!r} {self.unit} is outside the accepted range "
                             f"[{self.lo:g}, {self.hi:g}] {self.unit}{context} ({self.why}; docs/fmu.md, Limits)")


def _lengths(names: str, lo: float, hi: float, why: str) -> dict[str, Limit]:
    return {n: Limit(lo, hi, "m", why) for n in names.split()}


PARAMETER_LIMITS: dict[str, Limit] = {
    "com_height": Limit(0.1, 10.0, "m", "a humanoid's CoM height; keeps eta = sqrt(g / z_c) in [0.1, 32] 1/s"),
    "gravity": Limit(0.1, 100.0, "m/s2", "from a small moon to 10 g"),
    "sampling_time": Limit(1e-4, 1.0, "s", "the MPC period"),
    **{n: Limit(0.0, DURATION, "s", "horizons and step timing")
       for n in ("control_horizon", "preview_horizon", "step_duration", "double_support_duration",
                 "initial_double_support_duration")},
    **_lengths("footprint_x footprint_y kar_x kar_y lateral_displacement crossing_x crossing_y foot_length "
               "foot_width obstacle_margin min_region_size step_height", 0.0, STEP, "sizes of feet, boxes, steps"),
    "crossing_offset_y": Limit(-STEP, STEP, "m", "sizes of feet, boxes, steps"),
    **{n: Limit(0.0, WEIGHT, "1", "QP weights; larger ones ruin the QP's conditioning")
       for n in ("footstep_weight", "fallback_slack_weight", "zmp_centering_weight")},
    "swing_max_speed": Limit(0.0, 100.0, "m/s", "a swing foot's speed"),
    "min_single_support": Limit(0.0, DURATION, "s", "horizons and step timing"),
    "timing_margin": Limit(0.0, STEP, "m", "sizes of feet, boxes, steps"),
    "stride_x": Limit(-STEP, STEP, "m", "sizes of feet, boxes, steps"),
    "stride_y": Limit(-STEP, STEP, "m", "sizes of feet, boxes, steps"),
    **_lengths("initial_left_foot_x initial_left_foot_y initial_right_foot_x initial_right_foot_y",
               -WORLD, WORLD, "positions in a 1000 km world frame"),
}

INPUT_LIMITS: dict[str, Limit] = {
    **_lengths("com_x com_y com_z zmp_x zmp_y", -WORLD, WORLD, "positions in a 1000 km world frame"),
    **{n: Limit(-100.0, 100.0, "m/s", "a CoM speed") for n in ("com_vx", "com_vy", "com_vz")},
}
OBSTACLE_LIMITS: dict[str, Limit] = {  # obstacleN_<suffix>, checked while obstacleN_active
    "x": Limit(-WORLD, WORLD, "m", "positions in a 1000 km world frame"),
    "y": Limit(-WORLD, WORLD, "m", "positions in a 1000 km world frame"),
    "size_x": Limit(0.0, 100.0, "m", "an obstacle's size (must also be > 0)"),
    "size_y": Limit(0.0, 100.0, "m", "an obstacle's size (must also be > 0)"),
}
FOOTSTEP_LIMIT = Limit(-WORLD, WORLD, "m", "positions in a 1000 km world frame")


def check_parameters(p: dict[str, Any]) -> None:
    """Range checks of the parameters that ISMPCParams does not bound (before building anything)."""
    for name, limit in PARAMETER_LIMITS.items():
        limit.check(name, float(p[name]))
    n = int(p["n_steps"])
    if not 0 <= n <= MAX_PLAN_STEPS:
        raise InputError(f"n_steps: {n} is outside the accepted range [0, {MAX_PLAN_STEPS}] (docs/fmu.md, Limits)")
    delta = float(p["sampling_time"])
    for name in ("preview_horizon", "control_horizon"):
        samples = float(p[name]) / delta
        if samples > MAX_HORIZON_SAMPLES + 1e-6:
            raise InputError(
                f"{name}: {float(p[name])!r} s / sampling_time {delta!r} s = {samples:.6g} samples, more than "
                f"the {MAX_HORIZON_SAMPLES} accepted (the QPs would be too large to solve every sample; "
                f"docs/fmu.md, Limits): raise sampling_time or shorten the horizon")


def check_inputs(inputs: dict[str, Any], names: Iterable[str]) -> list[float]:
    """The measured quantities ``names``, range-checked (which also rejects NaN and infinities)."""
    values = [inputs[n] for n in names]
    for n, v in zip(names, values):
        lim = INPUT_LIMITS[n]
        if not lim.lo <= v <= lim.hi:
            lim.check(n, v, "; step rejected, state unchanged")
    return values


def check_obstacle(inputs: dict[str, Any], active: str, names: tuple[str, str, str, str]) -> tuple[float, ...]:
    """Centre and size ``(x, y, size_x, size_y)`` of an active obstacle, range-checked."""
    values = tuple(inputs[n] for n in names)
    for n, v, lim in zip(names, values, OBSTACLE_LIMITS.values()):
        lim.check(n, v, f" while {active} is true; step rejected, state unchanged")
    for n, v in zip(names[2:], values[2:]):
        if not v > 0.0:
            raise InputError(f"{n}: must be > 0 [m] while {active} is true, got {v!r}; step rejected, state unchanged")
    return values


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
                FOOTSTEP_LIMIT.check(f"plan_file: {foot}", float(v))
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
            FOOTSTEP_LIMIT.check(f"plan_file: footstep {i}: {key}", float(fs[key]))
        if fs.get("yaw", 0.0) != 0:
            raise InputError(f"plan_file: footstep {i}: yaw must be 0 rad (orientations are not supported yet)")
        if fs["foot"] not in ("left", "right"):
            raise InputError(f"plan_file: footstep {i}: foot must be 'left' or 'right', got {fs['foot']!r:.100}")
        steps.append((float(fs["x"]), float(fs["y"]), str(fs["foot"])))
    return steps, feet


# ---------------------------------------------------------------------------
# docs
# ---------------------------------------------------------------------------
def limits_table() -> str:
    """The *Limits* table of docs/fmu.md."""
    rows = ["| variable | accepted range | unit | why |", "|---|---|---|---|"]
    for name, lim in {**PARAMETER_LIMITS, **INPUT_LIMITS,
                      **{f"obstacleN_{k}": v for k, v in OBSTACLE_LIMITS.items()}}.items():
        rows.append(f"| `{name}` | [{lim.lo:g}, {lim.hi:g}] | {lim.unit} | {lim.why} |")
    rows.append(f"| `n_steps`, footsteps of `plan_file` | at most {MAX_PLAN_STEPS} | - | plan size |")
    rows.append(f"| `plan_file` footstep / feet x, y | [{FOOTSTEP_LIMIT.lo:g}, {FOOTSTEP_LIMIT.hi:g}] | m | "
                f"{FOOTSTEP_LIMIT.why} |")
    rows.append(f"| `plan_file` | a regular file of at most {MAX_PLAN_FILE_BYTES} bytes | - | a FIFO or device "
                f"would block the host |")
    rows.append(f"| `preview_horizon / sampling_time`, `control_horizon / sampling_time` | at most "
                f"{MAX_HORIZON_SAMPLES} | samples | QP size, solved every sample |")
    return "\n".join(rows)
