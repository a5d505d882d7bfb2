"""Serialized FMU state of the NonConvexISMPC FMU: a safe, versioned, self-describing format.

Shipped in the FMU's ``resources/`` next to the slave (product-unique module name). Bytes from
``fmi2DeSerializeFMUstate`` are untrusted: they are never unpickled or evaluated. The layout is

    magic (16 bytes) | format version (uint32 LE) | payload length (uint64 LE) |
    SHA-256 of the payload (32 bytes) | payload (UTF-8 JSON)

and the payload is ``{"model": MODEL, "layout": LAYOUT, "context": {...}, "controller": {...} | null}``
(docs/fmu.md, *FMU state*). Floats are JSON numbers (Python writes the shortest repr, which reads
back bit for bit; NaN/Infinity as JSON's extensions); numpy arrays are float64, little endian,
base64 with their shape. The digest catches truncation and accidental corruption (it is no
signature: anyone can write a valid state, which is why every field is checked here).

:func:`decode` returns the same plain *snapshot* (dicts, lists, scalars, float64 arrays) that
:func:`encode` takes, after checking every key, type, shape and size; the slave then checks it
against its own variables and rebuilds its objects. Any problem raises :class:`StateError`.
"""

from __future__ import annotations

import base64
import binascii
import dataclasses
import hashlib
import json
import math
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

from nonconvex_ismpc_core.controller import ControllerState
from nonconvex_ismpc_core.swing import SwingPlan
from nonconvex_ismpc_fmu_inputs import MAX_PLAN_STEPS

MAGIC = b"NCISMPC-FMUSTATE"  # 16 bytes
FORMAT_VERSION = 1  # of the envelope (header + JSON payload)
MODEL = "NonConvexISMPC"
#: Layout of the snapshot (bump when a field is added to Context / ControllerState).
LAYOUT = 6  # 3: the safe format (2 was pickled, with ControllerState.warm_dual); 4: the timing adaptation's clock;
#: 5: its shortening decided in double support (ControllerState.ds_shift); 6: SwingPlan.bounded (swing_max_accel)
_HEADER = struct.Struct("<16sIQ32s")

MAX_STATE_BYTES = 64 * 2**20  # far above the largest plan's state (MAX_PLAN_STEPS footsteps)
MAX_FOOTSTEPS = MAX_PLAN_STEPS
MAX_TEXT = 4096  # characters of a string parameter or of the error message
MAX_ENTRIES = 1024  # parameters, inputs, outputs, warm-start stores
MAX_VECTOR = 1_000_000  # elements of a warm-start vector

CONTEXT_FIELDS = ("parameters", "inputs", "outputs", "footsteps", "feet", "start_time", "k", "initialized",
                  "error", "qp_status")
CONTROLLER_FIELDS = ("k", "landed", "feet_pos", "feet_vel", "zmp", "warm", "warm_dual", "warm_key", "swing",
                     "swing_step_index", "clock_shift", "adapted_step", "step_shift", "timing_step", "swing_clock",
                     "ds_shift")
SWING_FIELDS = ("y_start_phase", "acc", "bounded")


class StateError(ValueError):
    """Bytes or a snapshot that are not a state of this FMU; ``str`` says what is wrong."""


@dataclass(frozen=True)
class Rejected:
    """What ``fmi2DeSerializeFMUstate`` hands back for bytes :func:`decode` refused (pythonfmu
    gives that call no way to fail safely); ``fmi2SetFMUstate`` of it fails with the reason."""

    reason: str


# ---------------------------------------------------------------------------
# bytes <-> snapshot
# ---------------------------------------------------------------------------
def encode(snapshot: dict[str, Any]) -> bytes:
    """The bytes of a snapshot (as made by the slave's ``_get_fmu_state``)."""
    payload = json.dumps({"model": MODEL, "layout": LAYOUT, "context": snapshot["context"],
                          "controller": snapshot["controller"]},
                         default=_array_to_json, separators=(",", ":"), allow_nan=True).encode("utf-8")
    return _HEADER.pack(MAGIC, FORMAT_VERSION, len(payload), hashlib.sha256(payload).digest()) + payload


def decode(data: bytes) -> dict[str, Any]:
    """The checked snapshot in ``data``; raises :class:`StateError` naming the first problem."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise StateError(f"expected bytes, got {type(data).__name__}")
    data = bytes(data)
    if len(data) < _HEADER.size:
        raise StateError(f"{len(data)} bytes: too short for the {_HEADER.size}-byte header (truncated?)")
    if len(data) > MAX_STATE_BYTES:
        raise StateError(f"{len(data)} bytes: larger than the {MAX_STATE_BYTES}-byte limit")
    magic, version, length, digest = _HEADER.unpack_from(data)
    if magic != MAGIC:
        raise StateError("not a NonConvexISMPC FMU state (wrong magic bytes; states of builds before the safe "
                         "format, which were pickled, are not accepted)")
    if version != FORMAT_VERSION:
        raise StateError(f"format version {version}, this FMU reads version {FORMAT_VERSION}")
    payload = data[_HEADER.size:]
    if length != len(payload):
        raise StateError(f"the header announces {length} payload bytes, {len(payload)} follow (truncated?)")
    if hashlib.sha256(payload).digest() != digest:
        raise StateError("the payload does not match its SHA-256 digest (corrupted)")
    try:
        doc = json.loads(payload.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise StateError(f"the payload is not valid JSON: {type(exc).__name__}: {exc}") from None
    _keys("state", doc, ("model", "layout", "context", "controller"))
    if doc["model"] != MODEL:
        raise StateError(f"a state of model {doc['model']!r}, not {MODEL!r}")
    if doc["layout"] != LAYOUT or type(doc["layout"]) is not int:
        raise StateError(f"state layout {doc['layout']!r}, this FMU reads layout {LAYOUT}")
    context = _context(doc["context"])
    controller = None if doc["controller"] is None else _controller(doc["controller"])
    return {"context": context, "controller": controller}


# ---------------------------------------------------------------------------
# checks (each returns the value in the snapshot's form)
# ---------------------------------------------------------------------------
def _keys(where: str, value: Any, keys: tuple[str, ...]) -> None:
    if not isinstance(value, dict):
        raise StateError(f"{where}: expected an object, got {type(value).__name__}")
    if set(value) != set(keys):
        missing, extra = sorted(set(keys) - set(value)), sorted(set(value) - set(keys))
        raise StateError(f"{where}: missing keys {missing}, unknown keys {extra}")


def _scalar(where: str, value: Any, kinds: tuple[type, ...], finite: bool = False) -> Any:
    if type(value) not in kinds:  # exact types: bool is not an int here, an int is not a float
        raise StateError(f"{where}: expected {'/'.join(k.__name__ for k in kinds)}, got {type(value).__name__}")
    if type(value) is str and len(value) > MAX_TEXT:
        raise StateError(f"{where}: a string of {len(value)} characters (limit {MAX_TEXT})")
    if finite and not math.isfinite(value):
        raise StateError(f"{where}: must be finite, got {value!r}")
    return value


def _int(where: str, value: Any, lo: int, hi: int) -> int:
    _scalar(where, value, (int,))
    if not lo <= value <= hi:
        raise StateError(f"{where}: {value} is outside [{lo}, {hi}]")
    return value


def _list(where: str, value: Any, max_len: int) -> list:
    if not isinstance(value, list):
        raise StateError(f"{where}: expected a list, got {type(value).__name__}")
    if len(value) > max_len:
        raise StateError(f"{where}: {len(value)} entries (limit {max_len})")
    return value


def _variables(where: str, value: Any, kinds: tuple[type, ...]) -> dict[str, Any]:
    if not isinstance(value, dict) or len(value) > MAX_ENTRIES:
        raise StateError(f"{where}: expected an object of at most {MAX_ENTRIES} variables")
    for name, v in value.items():
        _scalar(f"{where}.{name[:64]}", v, kinds)
    return value


def _point(where: str, value: Any) -> list[float]:
    if not isinstance(value, list) or len(value) != 2:
        raise StateError(f"{where}: expected [x, y]")
    return [_scalar(f"{where}[{i}]", v, (float,), finite=True) for i, v in enumerate(value)]


def _context(c: Any) -> dict[str, Any]:
    _keys("context", c, CONTEXT_FIELDS)
    _variables("context.parameters", c["parameters"], (bool, int, float, str))
    _variables("context.inputs", c["inputs"], (bool, int, float))
    for i, v in enumerate(_list("context.outputs", c["outputs"], MAX_ENTRIES)):
        _scalar(f"context.outputs[{i}]", v, (int, float))
    if c["footsteps"] is not None:
        for i, fs in enumerate(_list("context.footsteps", c["footsteps"], MAX_FOOTSTEPS)):
            if not isinstance(fs, list) or len(fs) != 3 or fs[2] not in ("left", "right"):
                raise StateError(f"context.footsteps[{i}]: expected [x, y, 'left' | 'right']")
            _point(f"context.footsteps[{i}]", fs[:2])
    if c["feet"] is not None:
        if not isinstance(c["feet"], list) or len(c["feet"]) != 2:
            raise StateError("context.feet: expected [[x, y], [x, y]]")
        for i, p in enumerate(c["feet"]):
            _point(f"context.feet[{i}]", p)
    _scalar("context.start_time", c["start_time"], (float,), finite=True)
    _int("context.k", c["k"], 0, 2**53)
    _scalar("context.initialized", c["initialized"], (bool,))
    if c["error"] is not None:
        _scalar("context.error", c["error"], (str,))
    _int("context.qp_status", c["qp_status"], 0, 2)
    return c


def _array(where: str, value: Any, shape: tuple[int | None, ...], max_size: int = MAX_VECTOR) -> np.ndarray:
    """A float64 array from its JSON form; ``None`` in ``shape``: any length (up to ``max_size``)."""
    _keys(where, value, ("shape", "f8"))
    dims = _list(f"{where}.shape", value["shape"], 4)
    if len(dims) != len(shape):
        raise StateError(f"{where}: expected {len(shape)} dimensions, got {len(dims)}")
    for i, (d, want) in enumerate(zip(dims, shape)):
        _int(f"{where}.shape[{i}]", d, 0, max_size)
        if want is not None and d != want:
            raise StateError(f"{where}: dimension {i} is {d}, expected {want}")
    size = math.prod(dims)
    if size > max_size:
        raise StateError(f"{where}: {size} elements (limit {max_size})")
    text = value["f8"]
    if not isinstance(text, str) or len(text) != 4 * math.ceil(8 * size / 3):
        raise StateError(f"{where}: the data does not hold {size} float64 values")
    try:
        raw = base64.b64decode(text, validate=True)
    except (binascii.Error, ValueError):
        raise StateError(f"{where}: the data is not base64") from None
    return np.frombuffer(raw, dtype="<f8").astype(float).reshape(dims)


def _vector_store(where: str, value: Any) -> dict[str, np.ndarray | None]:
    if not isinstance(value, dict) or len(value) > MAX_ENTRIES:
        raise StateError(f"{where}: expected an object of at most {MAX_ENTRIES} entries")
    out: dict[str, np.ndarray | None] = {}
    for name, v in value.items():
        if len(name) > 64:
            raise StateError(f"{where}: a key of {len(name)} characters")
        out[name] = None if v is None else _array(f"{where}.{name}", v, (None,))
    return out


def _controller(c: Any) -> dict[str, Any]:
    _keys("controller", c, CONTROLLER_FIELDS)
    out: dict[str, Any] = {
        "k": _int("controller.k", c["k"], 0, 2**53),
        "landed": _array("controller.landed", c["landed"], (2, None), 2 * (MAX_FOOTSTEPS + 2)),
        "zmp": _array("controller.zmp", c["zmp"], (2,)),
        "warm": _vector_store("controller.warm", c["warm"]),
        "warm_dual": _vector_store("controller.warm_dual", c["warm_dual"]),
        "swing_step_index": _int("controller.swing_step_index", c["swing_step_index"], -1, MAX_FOOTSTEPS),
        "adapted_step": _int("controller.adapted_step", c["adapted_step"], -1, MAX_FOOTSTEPS),
        "timing_step": _int("controller.timing_step", c["timing_step"], -1, MAX_FOOTSTEPS),
    }
    for name in ("clock_shift", "step_shift", "ds_shift"):  # [s], what the timing adaptation brought forward
        v = _scalar(f"controller.{name}", c[name], (float,), finite=True)
        if not 0.0 <= v <= 1e9:
            raise StateError(f"controller.{name}: must be in [0, 1e9] s, got {v!r}")
        out[name] = v
    if c["swing_clock"] is None:
        out["swing_clock"] = None
    else:
        sc = _list("controller.swing_clock", c["swing_clock"], 3)
        if len(sc) != 3:
            raise StateError("controller.swing_clock: expected [step, duration, offset]")
        out["swing_clock"] = (_int("controller.swing_clock[0]", sc[0], 0, MAX_FOOTSTEPS),
                              _scalar("controller.swing_clock[1]", sc[1], (float,), finite=True),
                              _scalar("controller.swing_clock[2]", sc[2], (float,), finite=True))
    for name in ("feet_pos", "feet_vel"):
        _keys(f"controller.{name}", c[name], ("left", "right"))
        out[name] = {f: _array(f"controller.{name}.{f}", c[name][f], (3,)) for f in ("left", "right")}
    key = _list("controller.warm_key", c["warm_key"], 8)
    out["warm_key"] = [_int(f"controller.warm_key[{i}]", v, -2**31, 2**31) for i, v in enumerate(key)]
    _keys("controller.swing", c["swing"], SWING_FIELDS)
    phase = c["swing"]["y_start_phase"]
    out["swing"] = {"y_start_phase": None if phase is None else _scalar("controller.swing.y_start_phase", phase,
                                                                       (float,), finite=True),
                    "acc": _array("controller.swing.acc", c["swing"]["acc"], (2,)),
                    "bounded": _scalar("controller.swing.bounded", c["swing"]["bounded"], (bool,))}
    return out


# ---------------------------------------------------------------------------
# ControllerState <-> snapshot
# ---------------------------------------------------------------------------
def controller_snapshot(st: ControllerState) -> dict[str, Any]:
    """A ControllerState as plain data (copies; float64 arrays, Python scalars)."""
    def vec(v: Any) -> np.ndarray:
        return np.array(v, dtype=np.float64)

    return {
        "k": int(st.k), "landed": vec(st.landed),
        "feet_pos": {f: vec(st.feet_pos[f]) for f in ("left", "right")},
        "feet_vel": {f: vec(st.feet_vel[f]) for f in ("left", "right")},
        "zmp": vec(st.zmp),
        "warm": {n: None if v is None else vec(v) for n, v in st.warm.items()},
        "warm_dual": {n: None if v is None else vec(v) for n, v in st.warm_dual.items()},
        "warm_key": [int(v) for v in st.warm_key],
        "swing": {"y_start_phase": None if st.swing.y_start_phase is None else float(st.swing.y_start_phase),
                  "acc": vec(st.swing.acc), "bounded": bool(st.swing.bounded)},
        "swing_step_index": int(st.swing_step_index),
        "clock_shift": float(st.clock_shift), "adapted_step": int(st.adapted_step),
        "step_shift": float(st.step_shift), "timing_step": int(st.timing_step),
        "swing_clock": None if st.swing_clock is None else [int(st.swing_clock[0]), float(st.swing_clock[1]),
                                                            float(st.swing_clock[2])],
        "ds_shift": float(st.ds_shift),
    }


def controller_state(c: dict[str, Any]) -> ControllerState:
    """The ControllerState of a checked snapshot (copies)."""
    return ControllerState(
        k=c["k"], landed=c["landed"].copy(), feet_pos={f: v.copy() for f, v in c["feet_pos"].items()},
        feet_vel={f: v.copy() for f, v in c["feet_vel"].items()}, zmp=c["zmp"].copy(),
        warm={n: None if v is None else v.copy() for n, v in c["warm"].items()},
        warm_dual={n: None if v is None else v.copy() for n, v in c["warm_dual"].items()},
        warm_key=tuple(c["warm_key"]),
        swing=SwingPlan(y_start_phase=c["swing"]["y_start_phase"], acc=c["swing"]["acc"].copy(),
                        bounded=c["swing"]["bounded"]),
        swing_step_index=c["swing_step_index"], clock_shift=c["clock_shift"], adapted_step=c["adapted_step"],
        step_shift=c["step_shift"], timing_step=c["timing_step"], swing_clock=c["swing_clock"],
        ds_shift=c["ds_shift"])


def check_controller_fields() -> None:
    """This format lists every field of ControllerState and SwingPlan: a field added there must be
    added here too (and LAYOUT bumped), or its value would be lost in a state round trip. Run at
    import, so that build_fmu.py fails rather than the FMU."""
    for cls, names in ((ControllerState, CONTROLLER_FIELDS), (SwingPlan, SWING_FIELDS)):
        have = tuple(f.name for f in dataclasses.fields(cls))
        if have != names:
            raise ImportError(f"{cls.__name__} fields {list(have)} differ from the FMU state format's {list(names)}: "
                              "update nonconvex_ismpc_fmu_state (and its LAYOUT)")


check_controller_fields()


# ---------------------------------------------------------------------------
# arrays
# ---------------------------------------------------------------------------
def _array_to_json(value: Any) -> dict[str, Any]:
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        return {"shape": list(value.shape), "f8": base64.b64encode(value.astype("<f8").tobytes()).decode("ascii")}
    raise TypeError(f"not part of the FMU state format: {type(value).__name__}")

