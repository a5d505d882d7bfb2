"""The NonConvexISMPC FMU (docs/fmu.md): build, fmpy validate, closed loop on an ideal LIP
through fmpy (manual stepping and simulate_fmu) against the library, libcosimpy against
fmpy, FMU state save/restore/serialize, bad inputs and parameters, random input sequences.

The FMU is built once per module (``python build_fmu.py`` into a tmp folder). pythonfmu
runs the slave in this process's interpreter, under the product-unique module names
``nonconvex_ismpc_fmu_slave`` / ``nonconvex_ismpc_core``.
"""

from __future__ import annotations

import ctypes
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams  # noqa: E402
from ismpc_core.lip import discrete_lip  # noqa: E402
from ismpc_core.lip_sim import simulate_lip  # noqa: E402
from fmu_src import nonconvex_ismpc_fmu_ports as ports  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
P = ISMPCParams()
DELTA = P.sampling_time
N_STEPS = 12
PLAN = FootstepPlan.from_walk(P, 0.2, 0.0, N_STEPS, "right", (0.0, 0.1), (0.0, -0.1))
N_SAMPLES = int(round((PLAN.end_time + 1.0) / DELTA))
STATE_INPUTS = tuple(p.name for p in ports.STATE_INPUTS)
FMI_DISCARD = 2
FMI_FATAL = 4  # pythonfmu 0.7: what an exception in a callback becomes (there is no fmi2Error from Python)
#: outputs that are not a function of the inputs (wall-clock time)
NON_REPRODUCIBLE = {"solve_time"}


# ---------------------------------------------------------------------------
# fixtures and a small host
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fmu")
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--out", str(out), "--no-validate"],
                   check=True, cwd=ROOT, capture_output=True)
    return out / "NonConvexISMPC.fmu"


@pytest.fixture(scope="module")
def md(fmu_path):
    return read_model_description(str(fmu_path))


@pytest.fixture(scope="module")
def unzipped(fmu_path, tmp_path_factory) -> str:
    return extract(str(fmu_path), unzipdir=str(tmp_path_factory.mktemp("unzipped")))


class Host:
    """One FMU instance driven through fmpy's FMU2Slave, by variable name, with captured log."""

    def __init__(self, md, unzipdir: str, name: str = "ismpc") -> None:
        self.md = md
        self.vars = {v.name: v for v in md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(self._log)
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(self._cb))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        self.real_out = [v for v in self.outputs if self.vars[v].type == "Real"]
        self.int_out = [v for v in self.outputs if self.vars[v].type == "Integer"]
        self._vr_real_out = [self.vars[n].valueReference for n in self.real_out]
        self._vr_int_out = [self.vars[n].valueReference for n in self.int_out]
        self._vr_state = [self.vars[n].valueReference for n in STATE_INPUTS]

    def _log(self, env, instance, status, category, message) -> None:
        self.messages.append((status, message.decode()))

    def log_text(self) -> str:
        return "\n".join(m for _, m in self.messages)

    def set(self, **values) -> None:
        for name, v in values.items():
            var = self.vars[name]
            vr = [var.valueReference]
            {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
             "String": self.fmu.setString}[var.type](vr, [v])

    def initialize(self, **parameters) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**parameters)
        self.fmu.exitInitializationMode()

    def set_state(self, s) -> None:
        self.fmu.setReal(self._vr_state, list(map(float, s)))

    def read(self) -> dict[str, float]:
        out = dict(zip(self.real_out, self.fmu.getReal(self._vr_real_out)))
        out.update(zip(self.int_out, self.fmu.getInteger(self._vr_int_out)))
        return out

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def lip_inputs(x: np.ndarray, y: np.ndarray) -> list[float]:
    """The measured state of the ideal LIP, as simulate_lip feeds it to ISMPC.step."""
    return [x[0], y[0], P.com_height, x[1], y[1], 0.0, x[2], y[2]]


def fmu_walk(host: Host, n: int) -> tuple[list[list[float]], list[dict[str, float]]]:
    """Closed loop FMU + ideal LIP (exact discretisation) for ``n`` samples: (inputs, outputs)."""
    A, B = discrete_lip(P.eta, DELTA)
    x = np.array([0.0, 0.0, 0.0])  # start at the feet midpoint, at rest (as simulate_lip)
    y = np.array([0.0, 0.0, 0.0])
    inputs, outputs = [], []
    for k in range(n):
        u = lip_inputs(x, y)
        host.set_state(u)
        host.fmu.doStep(k * DELTA, DELTA)
        o = host.read()
        x = A @ x + B * o["zmp_ref_vx"]
        y = A @ y + B * o["zmp_ref_vy"]
        inputs.append(u)
        outputs.append(o)
    return inputs, outputs


def library_next_footsteps(run) -> np.ndarray:
    """next_footstep as the FMU defines it (feet-reference midpoint when no footstep is left)."""
    rows = []
    for o in run.outputs:
        if len(o.footsteps):
            rows.append(o.footsteps[0])
        else:
            rows.append(0.5 * (o.lfoot_pos_ref[:2] + o.rfoot_pos_ref[:2]))
    return np.array(rows)


def library_outputs(o) -> dict[str, float]:
    """A few FMU outputs computed from an MPCOutput of the in-process library."""
    d = {}
    for prefix, v in (("com_ref_", o.com_pos_ref), ("com_ref_v", o.com_vel_ref), ("com_ref_a", o.com_acc_ref),
                      ("lfoot_ref_", o.lfoot_pos_ref), ("rfoot_ref_", o.rfoot_pos_ref),
                      ("lfoot_ref_v", o.lfoot_vel_ref), ("rfoot_ref_v", o.rfoot_vel_ref)):
        d.update({prefix + a: float(c) for a, c in zip("xyz", v)})
    d.update(zmp_ref_x=o.zmp_ref[0], zmp_ref_y=o.zmp_ref[1], dcm_x=o.dcm[0], dcm_y=o.dcm[1],
             feas_margin=o.margin, step_index=o.step_index, support_foot={"left": 1, "right": 2}[o.support_foot],
             phase={"double": 0, "single": 1}[o.phase], qp_status={"optimal": 0, "infeasible": 1, "failed": 2}[o.status])
    d.update(zip(("feas_xu_min", "feas_xu_max", "feas_yu_min", "feas_yu_max"), o.feasibility.bounds))
    return d


def max_diff(a: list[dict], b: list[dict], names) -> float:
    return max(abs(x[n] - y[n]) for x, y in zip(a, b) for n in names)


@pytest.fixture(scope="module")
def library_run():
    mpc = ISMPC(P, PLAN, mode="nonconvex")
    run = simulate_lip(mpc, N_SAMPLES * DELTA)
    return mpc, run


@pytest.fixture(scope="module")
def fmpy_walk(md, unzipped):
    host = Host(md, unzipped)
    host.initialize()
    inputs, outputs = fmu_walk(host, N_SAMPLES)
    host.free()
    return inputs, outputs


# ---------------------------------------------------------------------------
# build and model description
# ---------------------------------------------------------------------------
def test_fmpy_validate_reports_no_problems(fmu_path):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_path)) == []


def test_the_model_description_declares_exactly_the_ports(md):
    """The slave declares its variables from the ports module: same names in the same order, types,
    causalities, units and start values; every Real has a declared unit and a description."""
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == ports.MODEL
    assert md.description == ports.DESCRIPTION and md.version == ports.VERSION
    assert md.defaultExperiment.stepSize == "0.01" or float(md.defaultExperiment.stepSize) == 0.01
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert [v.name for v in md.modelVariables] == [p.name for p in ports.VARIABLES]
    units = {u.name for u in md.unitDefinitions}
    assert units == set(ports.UNITS)
    fmi_type = {float: "Real", int: "Integer", bool: "Boolean", str: "String"}
    for v, port in zip(md.modelVariables, ports.VARIABLES):
        assert (v.type, v.causality, v.description) == (fmi_type[port.type], port.causality, port.description), v.name
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit == port.unit and v.unit in units, v.name
        if v.causality == "output":
            assert v.initial == "exact" and v.start is not None, v.name
            if v.type != "Real":
                assert v.variability == "discrete", v.name
        else:
            start = {"Real": float, "Integer": int, "Boolean": lambda s: s == "true", "String": str}[v.type](v.start)
            assert start == port.start and type(start) is port.type, v.name


def test_every_ismpc_setting_is_an_fmu_parameter_with_the_librarys_default():
    import dataclasses

    fields = {f.name: getattr(P, f.name) for f in dataclasses.fields(ISMPCParams)}
    ismpc = {p.name: p.start for p in ports.PARAMETERS if p.ismpc}
    assert ismpc == fields


def test_the_docs_tables_are_generated_from_the_ports():
    """docs/fmu.md's variable, code and limit tables are the ports' (build_fmu.py --doc-table)."""
    from fmu_src import fmu_docs

    text = (ROOT / "docs" / "fmu.md").read_text(encoding="utf-8")
    assert fmu_docs.update_markdown(text) == text, "docs/fmu.md is stale: run python build_fmu.py --doc-table"
    for port in ports.VARIABLES:
        unit = port.unit or "-"
        assert f"| `{port.name}` | {fmu_docs.FMI_TYPE[port.type]} | {unit} |" in text, port.name
    assert f"{len(ports.OUTPUTS)} outputs." in text


def test_the_fmu_carries_its_documentation_listing_every_port(fmu_path):
    """FMI 2.0: documentation/index.html, self-contained, with every variable, its unit and the codes."""
    import re
    import zipfile

    page = zipfile.ZipFile(fmu_path).read("documentation/index.html").decode("utf-8")
    assert page.startswith("<!DOCTYPE html>") and not re.search(r"<script|src=\"https?:", page)
    cell = "</td><td>"
    rows = re.findall(rf"<tr><td><code>(\w+)</code>{cell}(Real|Integer|Boolean|String){cell}([^<]*)</td>", page)
    fmi_type = {float: "Real", int: "Integer", bool: "Boolean", str: "String"}
    assert rows == [(p.name, fmi_type[p.type], p.unit or "-") for p in ports.VARIABLES]
    for enum in set(ports.CODES.values()):
        assert ports.code_list(enum) in page, enum.__name__
    for section in ("Errors and status codes", "Using it"):
        assert f"<h2>{section}</h2>" in page
    assert "fmu.doStep(" in page and "fmi2Discard" in page


def test_fmu_carries_the_library_under_a_unique_name(fmu_path):
    import zipfile

    names = zipfile.ZipFile(fmu_path).namelist()
    assert "resources/nonconvex_ismpc_fmu_slave.py" in names
    assert "resources/nonconvex_ismpc_core/controller.py" in names
    assert not [n for n in names if n.startswith("resources/ismpc_core")]
    assert zipfile.ZipFile(fmu_path).read("resources/slavemodule.txt").decode().strip() == "nonconvex_ismpc_fmu_slave"


def test_the_default_fmu_is_rebuilt_when_its_sources_changed(fmu_path, tmp_path):
    """ensure_fmu never hands a stale FMU to the co-simulation: it keeps a digest of the sources."""
    import shutil

    from cosim.fmu_host import ensure_fmu

    out = tmp_path / "dist"
    out.mkdir()
    fmu = out / fmu_path.name
    shutil.copy2(fmu_path, fmu)
    side = fmu.with_name(fmu.name + ".source-sha256")
    shutil.copy2(fmu_path.with_name(side.name), side)
    before = fmu.stat().st_mtime_ns
    assert ensure_fmu(build_dir=out) == fmu and fmu.stat().st_mtime_ns == before  # current: reused
    side.write_text("0" * 64 + "\n")  # as if ismpc_core had been edited since the build
    assert ensure_fmu(build_dir=out) == fmu
    assert fmu.stat().st_mtime_ns != before and side.read_text() == fmu_path.with_name(side.name).read_text()
    side.unlink()  # an FMU of unknown origin (no digest) is rebuilt too
    ensure_fmu(build_dir=out)
    assert side.is_file()


# ---------------------------------------------------------------------------
# closed loop on the ideal LIP: FMU == library
# ---------------------------------------------------------------------------
def test_fmpy_walk_matches_the_library(fmpy_walk, library_run, unzipped):
    _, outputs = fmpy_walk
    mpc, run = library_run
    assert len(outputs) == len(run.outputs) == N_SAMPLES
    fmu_next = np.array([[o["next_footstep_x"], o["next_footstep_y"]] for o in outputs])
    diff = np.max(np.abs(fmu_next - library_next_footsteps(run)))
    print(f"fmpy vs library: max |next_footstep difference| = {diff:.3g} m over {N_SAMPLES} samples")
    assert diff <= 1e-9
    lib = [library_outputs(o) for o in run.outputs]
    assert max_diff(outputs, lib, lib[0].keys()) <= 1e-9
    # landed footsteps: the swing foot's reference at each touch-down sample
    for n, s in enumerate(PLAN.steps):
        k = int(round(s.t_end / DELTA)) - 1
        foot = "lfoot" if s.swing_foot == "left" else "rfoot"
        landed = np.array([outputs[k][f"{foot}_ref_x"], outputs[k][f"{foot}_ref_y"]])
        assert np.max(np.abs(landed - mpc.state.landed[:, 2 + n])) <= 1e-9, n
    assert {o["qp_status"] for o in outputs} == {ports.QPStatus.optimal}
    assert all(math.isfinite(v) for o in outputs for v in o.values())
    # the slave ran an FMU's own copy of the library (from this FMU's resources, or from an earlier
    # instance of this FMU in the same interpreter), not this checkout's ismpc_core
    fmu_lib = Path(sys.modules["nonconvex_ismpc_core"].__file__).resolve()
    assert fmu_lib.parts[-3:] == ("resources", "nonconvex_ismpc_core", "__init__.py")
    assert not fmu_lib.is_relative_to(ROOT)
    assert Path(sys.modules["ismpc_core"].__file__).resolve().parent == ROOT / "ismpc_core"


def test_simulate_fmu_closed_loop_equals_manual_stepping(md, unzipped, fmpy_walk):
    from fmpy import simulate_fmu

    _, manual = fmpy_walk
    n = 400
    host = Host(md, unzipped, "sim")
    A, B = discrete_lip(P.eta, DELTA)
    lip = {"x": np.zeros(3), "y": np.zeros(3)}

    def step_finished(t, recorder) -> bool:
        o = host.read()
        lip["x"] = A @ lip["x"] + B * o["zmp_ref_vx"]
        lip["y"] = A @ lip["y"] + B * o["zmp_ref_vy"]
        host.set_state(lip_inputs(lip["x"], lip["y"]))
        return True

    res = simulate_fmu(unzipped, fmu_instance=host.fmu, stop_time=n * DELTA, output_interval=DELTA,
                       step_finished=step_finished, output=host.real_out + host.int_out, model_description=md,
                       terminate=False)
    host.free()
    assert len(res) == n + 1
    rows = [{name: float(r[name]) for name in host.real_out + host.int_out} for r in res[1:]]
    names = [v for v in host.real_out + host.int_out if v not in NON_REPRODUCIBLE]
    assert max_diff(rows, manual[:n], names) <= 1e-12


def test_a_multiple_step_size_substeps_on_the_mpc_prediction(md, unzipped):
    """doStep(t, 3 delta) == three doStep(delta) fed with the FMU's own (ideal LIP) references."""
    a, b = Host(md, unzipped, "a"), Host(md, unzipped, "b")
    a.initialize()
    b.initialize()
    for j in range(40):
        t = 3 * j * DELTA
        a.fmu.doStep(t, 3 * DELTA)
        for i in range(3):
            b.fmu.doStep(t + i * DELTA, DELTA)
            o = b.read()
            b.set(com_x=o["com_ref_x"], com_y=o["com_ref_y"], com_z=o["com_ref_z"], com_vx=o["com_ref_vx"],
                  com_vy=o["com_ref_vy"], com_vz=o["com_ref_vz"], zmp_x=o["zmp_ref_x"], zmp_y=o["zmp_ref_y"])
        oa, ob = a.read(), b.read()
        names = [v for v in oa if v not in NON_REPRODUCIBLE]
        assert max(abs(oa[n] - ob[n]) for n in names) <= 1e-12, t
        a.set(**{k: ob[f"{r}"] for k, r in (("com_x", "com_ref_x"), ("com_y", "com_ref_y"), ("com_vx", "com_ref_vx"),
                                               ("com_vy", "com_ref_vy"), ("zmp_x", "zmp_ref_x"), ("zmp_y", "zmp_ref_y"))})
    a.free()
    b.free()


# ---------------------------------------------------------------------------
# libcosimpy: an independent host, same inputs -> same outputs
# ---------------------------------------------------------------------------
def test_libcosimpy_replay_equals_fmpy(fmu_path, md, fmpy_walk):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    inputs, outputs = fmpy_walk
    n = len(inputs)
    vars_ = {v.name: v for v in md.modelVariables}
    real_out = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"
                and v.name not in NON_REPRODUCIBLE]
    int_out = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Integer"]
    ns = int(round(DELTA * 1e9))
    ex = CosimExecution.from_step_size(step_size=ns)
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu_path), instance_name="ismpc"))
    manip = CosimManipulator.create_override()
    obs = CosimObserver.create_last_value()
    assert ex.add_manipulator(manip) and ex.add_observer(obs)
    vr_in = [vars_[s].valueReference for s in STATE_INPUTS]
    vr_r = [vars_[s].valueReference for s in real_out]
    vr_i = [vars_[s].valueReference for s in int_out]
    worst = 0.0
    for k in range(n):
        assert manip.slave_real_values(idx, vr_in, inputs[k])
        assert ex.step(), k
        got = dict(zip(real_out, obs.last_real_values(idx, vr_r)))
        got.update(zip(int_out, obs.last_integer_values(idx, vr_i)))
        worst = max(worst, max(abs(got[m] - outputs[k][m]) for m in real_out + int_out))
    assert ex.status().current_time == n * ns
    print(f"libcosimpy vs fmpy: max |difference| = {worst:.3g} over {n} steps")
    assert worst <= 1e-12


# ---------------------------------------------------------------------------
# FMU state
# ---------------------------------------------------------------------------
def _replay(host: Host, inputs, k0: int, n: int, **extra) -> list[dict]:
    out = []
    for k in range(k0, k0 + n):
        host.set_state(inputs[k])
        host.set(**extra)
        host.fmu.doStep(k * DELTA, DELTA)
        out.append(host.read())
    return out


def test_state_save_restore_and_serialize_reproduce_the_run(md, unzipped, fmpy_walk):
    inputs, _ = fmpy_walk
    obstacle = dict(obstacle1_active=True, obstacle1_x=0.75, obstacle1_y=-0.1, obstacle1_size_x=0.04,
                    obstacle1_size_y=0.07)
    host = Host(md, unzipped)
    host.initialize()
    k0, n = 330, 150  # save in the single support of step 3, run across a touch-down
    _replay(host, inputs, 0, k0, **obstacle)
    state = host.fmu.getFMUState()
    blob = host.fmu.serializeFMUState(state)
    first = _replay(host, inputs, k0, n, **obstacle)
    host.fmu.setFMUState(state)
    again = _replay(host, inputs, k0, n, **obstacle)
    names = [v for v in first[0] if v not in NON_REPRODUCIBLE]
    assert max_diff(first, again, names) == 0.0
    assert any(o["region_count"] > 3 for o in first)  # the obstacle was decomposed around
    host.fmu.freeFMUState(state)
    host.free()
    # a fresh instance (other parameters before the restore) continues from the serialized state
    other = Host(md, unzipped, "other")
    other.initialize(nonconvex=False, n_steps=3)
    restored = other.fmu.deserializeFMUState(blob)
    other.fmu.setFMUState(restored)
    other.fmu.freeFMUState(restored)
    third = _replay(other, inputs, k0, n, **obstacle)
    assert max_diff(first, third, names) == 0.0
    other.free()


# ---------------------------------------------------------------------------
# bad input never crashes the host
# ---------------------------------------------------------------------------
def _expect_discard(host: Host, t: float, h: float, *words: str) -> None:
    host.messages.clear()
    with pytest.raises(FMICallException) as exc:
        host.fmu.doStep(t, h)
    assert exc.value.status == FMI_DISCARD
    for w in words:
        assert w in host.log_text(), (w, host.log_text())


def test_bad_inputs_are_discarded_naming_the_variable_and_leave_the_state_unchanged(md, unzipped, fmpy_walk):
    inputs, reference = fmpy_walk
    host = Host(md, unzipped)
    host.initialize()
    _replay(host, inputs, 0, 100)
    t = 100 * DELTA
    for name, value in (("com_vx", math.nan), ("zmp_y", math.inf), ("com_z", -math.inf)):
        host.set_state(inputs[100])
        host.set(**{name: value})
        _expect_discard(host, t, DELTA, name)
    host.set_state(inputs[100])
    host.set(obstacle2_active=True, obstacle2_x=0.5, obstacle2_y=0.0, obstacle2_size_x=-0.04)
    _expect_discard(host, t, DELTA, "obstacle2_size_x")
    host.set(obstacle2_size_x=0.04, obstacle2_y=math.nan)
    _expect_discard(host, t, DELTA, "obstacle2_y")
    host.set(obstacle2_active=False)  # an inactive obstacle's values are ignored
    for h in (0.015, 0.0, -0.01, math.nan, math.inf, 1e9):
        _expect_discard(host, t, h, "communicationStepSize", "sampling_time")
    _expect_discard(host, t + DELTA, DELTA, "currentCommunicationPoint")
    rest = _replay(host, inputs, 100, 50)  # nothing of the above changed the state
    names = [v for v in rest[0] if v not in NON_REPRODUCIBLE]
    assert max_diff(rest, reference[100:150], names) <= 1e-12
    host.free()


@pytest.mark.parametrize("parameters, word", [
    ({"com_height": -0.75}, "com_height"),
    ({"double_support_duration": 1.0}, "double_support_duration"),
    ({"control_horizon": 1.005}, "control_horizon"),
    ({"n_steps": -2}, "n_steps"),
    ({"initial_left_foot_y": math.nan}, "initial_left_foot_y"),
    ({"tail": "sideways"}, "tail"),
    ({"qp_solver": "no_such_solver"}, "qp_solver"),
    ({"plan_file": "/nonexistent/plan.json"}, "plan_file"),
])
def test_invalid_parameters_fail_initialization_naming_the_parameter_and_a_new_instance_works(
        md, unzipped, parameters, word):
    host = Host(md, unzipped, "bad")
    _expect_failed_initialization(host, word, **parameters)
    _expect_discard(host, 0.0, DELTA, word, "initialization failed")  # a host that steps anyway
    host.free()
    good = Host(md, unzipped, "good")
    good.initialize()
    good.fmu.doStep(0.0, DELTA)
    assert good.read()["qp_status"] == ports.QPStatus.optimal
    good.free()


def _expect_failed_initialization(host: Host, *words: str, **parameters) -> None:
    """exitInitializationMode fails (fmi2Fatal, the only non-OK status pythonfmu 0.7 allows there)
    and the log names the parameter."""
    host.messages.clear()
    with pytest.raises(FMICallException) as exc:
        host.initialize(**parameters)
    assert exc.value.function == "fmi2ExitInitializationMode" and exc.value.status == FMI_FATAL
    for w in ("initialization failed", *words):
        assert w in host.log_text(), (w, host.log_text())


def test_reset_gives_a_fresh_instance(md, unzipped):
    host = Host(md, unzipped)
    _expect_failed_initialization(host, "com_height", com_height=-1.0)
    _expect_discard(host, 0.0, DELTA, "com_height")
    host.fmu.reset()
    host.initialize()
    host.fmu.doStep(0.0, DELTA)
    host.free()


def test_a_list_of_variables_reads_as_each_variable_alone(md, unzipped):
    """fmi2GetReal / fmi2GetInteger of a list of value references (the slave answers a list of
    outputs in one call, issue #17's loop speed-up) give, for any list (every variable of the type,
    the outputs alone, reversed, a repeated one, one variable), each variable's own value: the one
    a single-variable read gives, before the first doStep, during a walk and after a state restore."""
    host = Host(md, unzipped, "reads")
    host.initialize()

    def check():
        for kind, get in (("Real", host.fmu.getReal), ("Integer", host.fmu.getInteger)):
            names = [v.name for v in md.modelVariables if v.type == kind]
            outs = [n for n in names if host.vars[n].causality == "output"]
            alone = {n: get([host.vars[n].valueReference])[0] for n in names}
            for lst in (names, names[::-1], outs, outs[::-1], outs[:2], [outs[-1], outs[0], outs[-1]]):
                assert get([host.vars[n].valueReference for n in lst]) == [alone[n] for n in lst], (kind, lst)

    check()  # the rest outputs
    fmu_walk(host, 40)
    check()
    state = host.fmu.getFMUState()
    for k in range(40, 45):  # on: the outputs change
        host.fmu.doStep(k * DELTA, DELTA)
    host.fmu.setFMUState(state)  # a new context: the reads follow it
    check()
    host.fmu.freeFMUState(state)
    host.free()


def test_plan_file_footsteps_match_the_library(md, unzipped, tmp_path):
    steps = [(0.15, -0.1, "right"), (0.3, 0.12, "left"), (0.45, -0.08, "right"), (0.5, 0.1, "left")]
    path = tmp_path / "plan.json"
    path.write_text(json.dumps({"left_foot": [0.0, 0.1], "right_foot": [0.0, -0.1],
                                "footsteps": [{"x": x, "y": y, "foot": f} for x, y, f in steps]}))
    plan = FootstepPlan.from_footsteps(P, steps, (0.0, 0.1), (0.0, -0.1))
    n = int(round((plan.end_time + 0.5) / DELTA))
    run = simulate_lip(ISMPC(P, plan, mode="nonconvex"), n * DELTA)
    host = Host(md, unzipped)
    host.initialize(plan_file=str(path))
    _, outputs = fmu_walk(host, n)
    host.free()
    fmu_next = np.array([[o["next_footstep_x"], o["next_footstep_y"]] for o in outputs])
    assert np.max(np.abs(fmu_next - library_next_footsteps(run))) <= 1e-9
    bad = tmp_path / "bad.json"
    for text, word in (("{not json", "not valid JSON"), ('[{"x": 0.1, "y": -0.1, "foot": "middle"}]', "foot"),
                       ('[{"x": 0.1, "y": -0.1, "foot": "right"}, {"x": 0.2, "y": -0.1, "foot": "right"}]',
                        "alternate")):
        bad.write_text(text)
        host = Host(md, unzipped, "bad_plan")
        _expect_failed_initialization(host, "plan_file", word, plan_file=str(bad))
        host.free()


# ---------------------------------------------------------------------------
# random input sequences: no crash, no NaN on fmi2OK
# ---------------------------------------------------------------------------
OBSTACLE1 = ("obstacle1_active", "obstacle1_x", "obstacle1_y", "obstacle1_size_x", "obstacle1_size_y")
weird = st.sampled_from([math.nan, math.inf, -math.inf, 1e6, -1e6, 1e300])


def _step(state, obstacle, corrupt, h) -> dict:
    """Plausible measured state and obstacle, sometimes one input replaced by a weird value."""
    u = dict(zip(STATE_INPUTS, state))
    u["com_z"] += P.com_height
    u.update(zip(OBSTACLE1, obstacle))
    if corrupt is not None:
        u[corrupt[0]] = corrupt[1]
    u["h"] = h
    return u


step_input = st.builds(
    _step,
    st.lists(st.floats(-0.3, 0.3), min_size=8, max_size=8),
    st.tuples(st.booleans(), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-0.1, 0.3), st.floats(-0.1, 0.3)),
    st.one_of(st.none(), st.tuples(st.sampled_from(STATE_INPUTS + OBSTACLE1[1:]), weird)),
    st.sampled_from([DELTA, DELTA, DELTA, 2 * DELTA, 0.015]),
)


@pytest.fixture(scope="module")
def random_host(md, unzipped):
    host = Host(md, unzipped, "random")
    yield host
    host.free()


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                   HealthCheck.too_slow])
@given(seq=st.lists(step_input, min_size=1, max_size=25), nonconvex=st.booleans())
def test_random_input_sequences_never_crash_or_output_nan(random_host, seq, nonconvex):
    host = random_host
    host.fmu.reset()
    host.messages.clear()
    host.initialize(nonconvex=nonconvex)
    t = 0.0
    for u in seq:
        h = u.pop("h")
        host.set(**u)
        try:
            host.fmu.doStep(t, h)
        except FMICallException as exc:
            assert exc.status == FMI_DISCARD
            assert host.messages, "a discarded step must say why"
            event("discarded step")
            continue
        event("OK step")
        t += h
        out = host.read()
        bad = [k for k, v in out.items() if not math.isfinite(v)]
        assert not bad, bad
