"""fmpy host side of the gait-generator FMU: variables addressed by name.

:class:`FMUComponent` wraps an fmpy ``FMU2Slave``: it reads the model
description once (plain data: name -> value reference and type), sets
parameters and inputs from dictionaries and returns outputs as a dictionary.
:func:`ensure_fmu` finds the FMU built by ``build_fmu.py`` or (re)builds it from
the checkout when it is missing or stale.
"""

from __future__ import annotations

import importlib.util
import shutil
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


class FMUComponent:
    """A co-simulation FMU instance driven through fmpy, with name-based access."""

    def __init__(self, fmu_path: str | Path, instance_name: str = "ismpc", logging: bool = False) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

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
        self._out_names: list[str] = []
        self._out_groups: dict[str, tuple[list[str], list[int]]] = {}

    # -- variables ---------------------------------------------------------------------
    def _var(self, name: str):
        try:
            return self.variables[name]
        except KeyError:
            raise FMUError(f"{name}: no such variable in {self.path.name}") from None

    def set(self, values: Mapping[str, Any]) -> None:
        """Set variables of any type by name."""
        groups: dict[str, tuple[list[int], list[Any]]] = {}
        for name, value in values.items():
            v = self._var(name)
            vrs, vals = groups.setdefault(v.type, ([], []))
            vrs.append(v.valueReference)
            vals.append(value)
        for t, (vrs, vals) in groups.items():
            if t == "Real":
                self.slave.setReal(vrs, [float(x) for x in vals])
            elif t in ("Integer", "Enumeration"):
                self.slave.setInteger(vrs, [int(x) for x in vals])
            elif t == "Boolean":
                self.slave.setBoolean(vrs, [bool(x) for x in vals])
            elif t == "String":
                self.slave.setString(vrs, [str(x) for x in vals])

    def watch(self, names: Iterable[str]) -> None:
        """Declare the outputs :meth:`outputs` returns (grouped by type once)."""
        self._out_names = list(names)
        self._out_groups = {}
        for name in self._out_names:
            v = self._var(name)
            names_t, vrs = self._out_groups.setdefault(v.type, ([], []))
            names_t.append(name)
            vrs.append(v.valueReference)

    def outputs(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for t, (names, vrs) in self._out_groups.items():
            if t == "Real":
                vals = self.slave.getReal(vrs)
            elif t in ("Integer", "Enumeration"):
                vals = self.slave.getInteger(vrs)
            elif t == "Boolean":
                vals = self.slave.getBoolean(vrs)
            else:
                vals = self.slave.getString(vrs)
            out.update(zip(names, vals))
        return out

    # -- lifecycle ---------------------------------------------------------------------
    def initialize(self, start_time: float = 0.0) -> None:
        self.slave.setupExperiment(startTime=start_time)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def do_step(self, t: float, h: float) -> None:
        from fmpy.fmi1 import FMICallException

        try:
            self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except FMICallException as e:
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
