"""fmpy host side of the gait-generator FMU: variables addressed by name.

:class:`FMUComponent` wraps an fmpy ``FMU2Slave``: it reads the model
description once (plain data: name -> value reference and type), sets
parameters and inputs from dictionaries and returns outputs as a dictionary.
The value references of a set of names are grouped by type and packed into
ctypes arrays once (:class:`_Layout`), so that each exchange at 100 Hz is one
``fmi2SetReal`` / ``fmi2GetReal`` (``fmi2GetInteger``) call per type with
prebuilt arrays. :func:`ensure_fmu` finds the FMU built by ``build_fmu.py`` or (re)builds it from
the checkout when it is missing or stale.
"""

from __future__ import annotations

import ctypes
import importlib.util
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

FMU_NAME = "NonConvexISMPC.fmu"
REPO_ROOT = Path(__file__).resolve().parents[1]


class FMUError(RuntimeError):
    """The FMU could not be built, loaded or stepped; the message says what to do."""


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


class FMUComponent:
    """A co-simulation FMU instance driven through fmpy, with name-based access."""

    def __init__(self, fmu_path: str | Path, instance_name: str = "ismpc", logging: bool = False) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi1 import FMICallException
        from fmpy.fmi2 import FMU2Slave

        self._call_error = FMICallException  # what fmpy raises for an FMI status >= fmi2Error

        self.path = Path(fmu_path)
        self.md = read_model_description(str(self.path))
        if self.md.coSimulation is None:
            raise FMUError(f"{self.path}: not a co-simulation FMU")
        self.variables = {v.name: v for v in self.md.modelVariables}
        self._unzipdir = extract(str(self.path))
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self._unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.slave.instantiate(loggingOn=logging)
        self._closed = False
        self._watched = _Layout(())
        self._set_layouts: dict[tuple[str, ...], _Layout] = {}

    # -- variables ---------------------------------------------------------------------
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
        return _Layout(groups)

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
        out: dict[str, Any] = {}
        slave = self.slave
        for g in self._watched.groups:
            t = g.type
            if t == "Real":
                slave.fmi2GetReal(slave.component, g.vrs, len(g.vr_list), g.values)
                vals = g.values[:]  # a list of floats (slicing a ctypes array is cheaper than iterating it)
            elif t in ("Integer", "Enumeration"):
                slave.fmi2GetInteger(slave.component, g.vrs, len(g.vr_list), g.values)
                vals = g.values[:]
            elif t == "Boolean":
                vals = slave.getBoolean(g.vr_list)
            else:
                vals = slave.getString(g.vr_list)
            out.update(zip(g.names, vals))
        return out

    # -- lifecycle ---------------------------------------------------------------------
    def initialize(self, start_time: float = 0.0) -> None:
        self.slave.setupExperiment(startTime=start_time)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def do_step(self, t: float, h: float) -> None:
        try:
            self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except self._call_error as e:
            raise FMUError(f"doStep at t = {t:.3f} s failed ({e}); rerun with logging for the FMU's message") from e

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self.slave.terminate()
        finally:
            self.slave.freeInstance()
            shutil.rmtree(self._unzipdir, ignore_errors=True)

    def __enter__(self) -> "FMUComponent":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
