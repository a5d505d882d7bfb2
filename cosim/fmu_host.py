"""fmpy host side of the gait-generator FMU: variables addressed by name.

:class:`FMUComponent` wraps an fmpy ``FMU2Slave``: it reads the model
description once (plain data: name -> value reference and type), sets
parameters and inputs from dictionaries and returns outputs as a dictionary.
The value references of a set of names are grouped by type and packed into
ctypes arrays once (:class:`_Layout`), so that each exchange at 100 Hz is one
``fmi2SetReal`` / ``fmi2GetReal`` (``fmi2GetInteger``) call per type with
prebuilt arrays. :func:`ensure_fmu` finds the FMU built by ``build_fmu.py`` or (re)builds it from
the checkout when it is missing or stale.

The instance always logs into :attr:`FMUComponent.messages` (printed too with ``logging=True``),
so that a failed call's :class:`FMUError` carries the FMU's own reason. The FMU is extracted
into a folder whose path pythonfmu 0.7 can open (:func:`safe_extract_root`): its binary
crashes the host (SIGSEGV) on a resource path with any character that a file URI
percent-encodes other than the space (a non-ASCII letter, ``+``, ``@``, ...).
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import re
import shutil
import sys
import tempfile
import zipfile
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

FMU_NAME = "NonConvexISMPC.fmu"
REPO_ROOT = Path(__file__).resolve().parents[1]


class FMUError(RuntimeError):
    """The FMU could not be built, loaded or stepped; the message says what to do."""


class FMUParameterError(FMUError):
    """The FMU rejected its parameters at initialization; the message is the FMU's reason."""


#: Characters of a path that pythonfmu 0.7 finds again in its resource URI (it decodes only %20)
_SAFE_PATH = re.compile(r"[A-Za-z0-9_.~/ -]*")
#: fmi2Status names
_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


def is_safe_path(path: str | Path) -> bool:
    """True if pythonfmu 0.7 can load an FMU extracted under ``path`` (absolute, POSIX)."""
    return _SAFE_PATH.fullmatch(str(Path(path).resolve())) is not None


def safe_extract_root() -> Path:
    """A temporary folder for extracting FMUs: the system's (``TMPDIR``), else ``/tmp`` or
    ``/var/tmp``, whichever path pythonfmu 0.7 can open (:func:`is_safe_path`)."""
    candidates = [tempfile.gettempdir(), "/tmp", "/var/tmp"]
    for c in candidates:
        if os.path.isdir(c) and os.access(c, os.W_OK | os.X_OK) and is_safe_path(c):
            return Path(c)
    raise FMUError(f"no temporary folder with a path pythonfmu can load an FMU from (tried {candidates}): set "
                   "TMPDIR to a writable folder whose path has only ASCII letters, digits, '_', '.', '-', '/'")


def check_resources(unzipdir: Path) -> None:
    """The extracted FMU holds the pythonfmu slave its binary will import (the binary crashes the
    host when it does not)."""
    res = unzipdir / "resources"
    try:
        module = (res / "slavemodule.txt").read_text(encoding="ascii").strip().splitlines()[0]
    except (OSError, UnicodeDecodeError, IndexError):
        raise FMUError(f"{res}: no readable slavemodule.txt: not a pythonfmu FMU, or a damaged one") from None
    if not (res / f"{module}.py").is_file():
        raise FMUError(f"{res}: the slave module {module}.py named by slavemodule.txt is missing (damaged FMU)")


def ensure_fmu(path: str | Path | None = None, build_dir: str | Path | None = None) -> Path:
    """The FMU at ``path``; without one, ``dist/NonConvexISMPC.fmu`` built from the checkout.

    The default FMU is (re)built when it is missing or was built from other
    sources than the checkout's (``build_fmu.py`` keeps a digest of the slave,
    the library and the docs next to it), so an edit of ``ismpc_core`` is never
    silently co-simulated with a stale copy. An explicit ``path`` is used as is.
    """
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise FMUError(f"--fmu {p}: no such file (build it with `python build_fmu.py`)")
        return p
    out = Path(build_dir) if build_dir is not None else REPO_ROOT / "dist"
    fmu = out / FMU_NAME
    script = REPO_ROOT / "build_fmu.py"
    if not script.is_file():
        if fmu.is_file():
            return fmu
        raise FMUError(f"{fmu} is missing and build_fmu.py is not next to the cosim package: pass --fmu PATH")
    spec = importlib.util.spec_from_file_location("nonconvex_ismpc_build_fmu", script)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    if module.is_current(fmu):
        return fmu
    try:
        built = Path(module.build(out))
    except Exception as e:  # the builder's own message says what failed
        raise FMUError(f"building {fmu} failed: {e}") from e
    return built


#: FMI 2.0 C types of the variable types exchanged through the fast path (fmi2Real, fmi2Integer)
_C_TYPES = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Enumeration": ctypes.c_int}


@dataclass(frozen=True)
class _Group:
    """Variables of one type within a list of names: their names, positions in the list and value
    references (also as a ctypes ``fmi2ValueReference`` array), and for Real / Integer a ctypes
    value buffer that each exchange fills or reads (FMI copies the values during the call)."""

    type: str
    names: tuple[str, ...]
    positions: tuple[int, ...]
    vrs: Any  # ctypes array of c_uint
    vr_list: list[int]
    values: Any  # ctypes array of c_double / c_int (None for Boolean, String)
    whole: bool  # the group is the whole name list, in order


@dataclass(frozen=True)
class _Layout:
    """A fixed list of variable names, grouped by type (built once per list)."""

    groups: tuple[_Group, ...]
    #: the groups' names one after the other (the order of the dictionary ``outputs`` returns)
    names: tuple[str, ...] = ()


class FMUComponent:
    """A co-simulation FMU instance driven through fmpy, with name-based access."""

    def __init__(self, fmu_path: str | Path, instance_name: str = "ismpc", logging: bool = False) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi1 import FMICallException
        from fmpy.fmi2 import FMU2Slave

        self._call_error = FMICallException  # what fmpy raises for an FMI status >= fmi2Error
        self._closed = True  # until instantiated: close() then only removes the folder
        self._instantiated = False
        self._unzipdir: str | None = None
        self.messages: deque[tuple[str, str]] = deque(maxlen=200)  # (status, message), the latest
        self._print = logging

        self.path = Path(fmu_path)
        try:
            self.md = read_model_description(str(self.path))
        except (OSError, zipfile.BadZipFile) as e:
            raise FMUError(f"{self.path}: cannot read the FMU ({e})") from e
        if self.md.coSimulation is None:
            raise FMUError(f"{self.path}: not a co-simulation FMU")
        self.variables = {v.name: v for v in self.md.modelVariables}
        try:
            self._unzipdir = tempfile.mkdtemp(prefix="ismpc_fmu_", dir=safe_extract_root())
            extract(str(self.path), unzipdir=self._unzipdir)
            check_resources(Path(self._unzipdir))
            self.slave = FMU2Slave(
                guid=self.md.guid,
                unzipDirectory=self._unzipdir,
                modelIdentifier=self.md.coSimulation.modelIdentifier,
                instanceName=instance_name,
            )
            self._callbacks = self._logger_callbacks()  # kept: the FMU calls it until freed
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except BaseException:
            self._remove_folder()
            raise
        self._instantiated = True
        self._closed = False
        self._watched = _Layout(())
        self._set_layouts: dict[tuple[str, ...], _Layout] = {}

    # -- log -------------------------------------------------------------------------
    def _logger_callbacks(self):
        import fmpy
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        addLoggerProxy(ctypes.byref(cb))  # formats the variadic message
        return cb

    def _log(self, env, instance, status, category, message) -> None:
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        word = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        self.messages.append((word, text))
        if self._print:
            print(f"[{word}] {text}", file=sys.stderr)

    def reason(self) -> str:
        """The FMU's latest error messages (status error or fatal), else its latest message."""
        errors = [m for s, m in self.messages if s in ("error", "fatal", "discard")
                  and not m.startswith("Fatal py exception encountered")]  # pythonfmu's own, says nothing
        if errors:
            return errors[-1]
        return self.messages[-1][1] if self.messages else "the FMU logged no message"

    # -- variables ---------------------------------------------------------------------
    def names(self, causality: str) -> tuple[str, ...]:
        """The variables of a causality ("parameter", "input", "output") in the model description's
        order: the interface as this FMU declares it."""
        return tuple(v.name for v in self.md.modelVariables if v.causality == causality)

    @property
    def obstacle_inputs(self) -> int:
        """How many obstacles the FMU takes (its ``obstacleN_active`` inputs)."""
        return sum(1 for n in self.names("input") if re.fullmatch(r"obstacle\d+_active", n))

    def _var(self, name: str):
        try:
            return self.variables[name]
        except KeyError:
            raise FMUError(f"{name}: no such variable in {self.path.name}") from None

    def _layout(self, names: Iterable[str]) -> _Layout:
        names = tuple(names)
        by_type: dict[str, tuple[list[int], list[int]]] = {}
        for i, name in enumerate(names):
            v = self._var(name)
            positions, vrs = by_type.setdefault(v.type, ([], []))
            positions.append(i)
            vrs.append(v.valueReference)
        groups = tuple(
            _Group(t, tuple(names[i] for i in pos), tuple(pos), (ctypes.c_uint * len(vrs))(*vrs), vrs,
                   (_C_TYPES[t] * len(vrs))() if t in _C_TYPES else None, len(pos) == len(names))
            for t, (pos, vrs) in by_type.items()
        )
        return _Layout(groups, tuple(n for g in groups for n in g.names))

    def set(self, values: Mapping[str, Any]) -> None:
        """Set variables of any type by name (the grouping of a set of names is kept for the next
        call with the same names, in the same order)."""
        names = tuple(values)
        layout = self._set_layouts.get(names)
        if layout is None:
            layout = self._set_layouts[names] = self._layout(names)
        vals = list(values.values())
        slave = self.slave
        for g in layout.groups:
            t = g.type
            if t == "Real":
                g.values[:] = [float(v) for v in vals] if g.whole else [float(vals[i]) for i in g.positions]
                slave.fmi2SetReal(slave.component, g.vrs, len(g.vr_list), g.values)
            elif t in ("Integer", "Enumeration"):
                g.values[:] = [int(vals[i]) for i in g.positions]
                slave.fmi2SetInteger(slave.component, g.vrs, len(g.vr_list), g.values)
            elif t == "Boolean":
                slave.setBoolean(g.vr_list, [bool(vals[i]) for i in g.positions])
            elif t == "String":
                slave.setString(g.vr_list, [str(vals[i]) for i in g.positions])

    def watch(self, names: Iterable[str]) -> None:
        """Declare the outputs :meth:`outputs` returns (grouped by type once)."""
        self._watched = self._layout(names)

    def outputs(self) -> dict[str, float]:
        """The watched outputs by name, grouped by type (types in order of first appearance in
        :meth:`watch`'s names): one get call per type into the prebuilt buffers."""
        vals: list[Any] = []
        slave = self.slave
        watched = self._watched
        for g in watched.groups:
            t = g.type
            if t == "Real":
                slave.fmi2GetReal(slave.component, g.vrs, len(g.vr_list), g.values)
                vals += g.values[:]  # a list of floats (slicing a ctypes array is cheaper than iterating it)
            elif t in ("Integer", "Enumeration"):
                slave.fmi2GetInteger(slave.component, g.vrs, len(g.vr_list), g.values)
                vals += g.values[:]
            elif t == "Boolean":
                vals += slave.getBoolean(g.vr_list)
            else:
                vals += slave.getString(g.vr_list)
        # one dict from all the values: cheaper than updating it group by group
        return dict(zip(watched.names, vals))

    # -- lifecycle ---------------------------------------------------------------------
    def initialize(self, start_time: float = 0.0) -> None:
        """Set up and initialize; raises :class:`FMUParameterError` with the FMU's reason when it
        rejects its parameters."""
        self.messages.clear()
        self.slave.setupExperiment(startTime=start_time)
        self.slave.enterInitializationMode()
        try:
            self.slave.exitInitializationMode()
        except self._call_error as e:
            raise FMUParameterError(self.reason()) from e

    def do_step(self, t: float, h: float) -> None:
        self.messages.clear()
        try:
            self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except self._call_error as e:
            raise FMUError(f"doStep at t = {t:.3f} s failed ({e}): {self.reason()}") from e

    def close(self) -> None:
        """Terminate and free the instance, and remove the extracted FMU (always)."""
        if self._closed:
            self._remove_folder()
            return
        self._closed = True
        try:
            self.slave.terminate()
        except self._call_error:
            pass  # e.g. after a failed initialization: freeing is what matters
        finally:
            try:
                self.slave.freeInstance()
            finally:
                self._remove_folder()

    def _remove_folder(self) -> None:
        if self._unzipdir is not None:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            self._unzipdir = None

    def __enter__(self) -> "FMUComponent":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
