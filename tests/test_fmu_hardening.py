"""The FMU and its host under bad input (issue 13): unsafe state bytes, time and lifecycle,
invalid parameters, huge values, unbounded sizes, resource paths pythonfmu cannot open.

Fixtures and the small fmpy host come from test_fmu. Whatever could crash the host (a
segfault in pythonfmu's binary) runs in a child process, so that a crash fails one test
instead of killing pytest.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import pickle
import struct
import subprocess
import sys
import textwrap
import threading
import time
import zipfile
from pathlib import Path

import pytest

from test_fmu import (  # noqa: F401  (fixtures)
    DELTA,
    FMI_DISCARD,
    FMI_FATAL,
    NON_REPRODUCIBLE,
    ROOT,
    FMICallException,
    Host,
    _expect_discard,
    _expect_failed_initialization,
    _replay,
    fmpy_walk,
    fmu_path,
    max_diff,
    md,
    unzipped,
)

from fmu_src import nonconvex_ismpc_fmu_ports as ports  # noqa: E402  (the FMU's interface: names, ranges, codes)

K0 = 120  # samples run before the checks (in the first single support)
HEADER = struct.Struct("<16sIQ32s")  # the state envelope (docs/fmu.md, FMU state)


def _started(md, unzipped, fmpy_walk, name: str = "hard") -> Host:
    host = Host(md, unzipped, name)
    host.initialize()
    _replay(host, fmpy_walk[0], 0, K0)
    return host


def _continues_unchanged(host: Host, fmpy_walk, n: int = 30) -> None:
    """The run goes on exactly as the undisturbed one: nothing before changed the state."""
    inputs, reference = fmpy_walk
    rest = _replay(host, inputs, K0, n)
    names = [v for v in rest[0] if v not in NON_REPRODUCIBLE]
    assert max_diff(rest, reference[K0:K0 + n], names) <= 1e-12


def _expect_rejected_state(host: Host, blob: bytes, *words: str) -> None:
    host.messages.clear()
    state = host.fmu.deserializeFMUState(blob)  # pythonfmu gives this call no safe way to fail
    with pytest.raises(FMICallException) as exc:
        host.fmu.setFMUState(state)
    host.fmu.freeFMUState(state)
    assert exc.value.status == FMI_FATAL
    for w in ("state unchanged", *words):
        assert w in host.log_text(), (w, host.log_text())


def _reseal(blob: bytes, edit) -> bytes:
    """A crafted state: the payload edited by ``edit(doc)``, with a correct header and digest."""
    magic, version, _, _ = HEADER.unpack_from(blob)
    doc = json.loads(blob[HEADER.size:])
    edit(doc)
    payload = json.dumps(doc).encode()
    return HEADER.pack(magic, version, len(payload), hashlib.sha256(payload).digest()) + payload


# ---------------------------------------------------------------------------
# item 7: FMU state bytes are never unpickled
# ---------------------------------------------------------------------------
class _OpensAFile:
    """Unpickling this calls open(path, "w"): code run by the bytes."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return open, (self.path, "w")


def test_a_crafted_pickle_as_state_runs_no_code_and_is_rejected_leaving_the_state_unchanged(
        md, unzipped, fmpy_walk, tmp_path):
    marker = tmp_path / "the_pickle_ran"
    crafted = pickle.dumps({"version": 2, "context": _OpensAFile(marker), "controller": None})
    host = _started(md, unzipped, fmpy_walk)
    _expect_rejected_state(host, crafted, "not a NonConvexISMPC FMU state")
    assert not marker.exists()
    _continues_unchanged(host, fmpy_walk)
    host.free()


def test_serialized_state_is_the_documented_envelope_not_a_pickle(md, unzipped, fmpy_walk):
    host = _started(md, unzipped, fmpy_walk)
    state = host.fmu.getFMUState()
    blob = bytes(host.fmu.serializeFMUState(state))
    host.fmu.freeFMUState(state)
    host.free()
    magic, version, length, digest = HEADER.unpack_from(blob)
    assert magic == b"NCISMPC-FMUSTATE" and version == 1 and length == len(blob) - HEADER.size
    assert hashlib.sha256(blob[HEADER.size:]).digest() == digest
    doc = json.loads(blob[HEADER.size:])
    assert doc["model"] == "NonConvexISMPC" and doc["context"]["k"] == K0 and doc["controller"]["k"] == K0


@pytest.fixture(scope="module")
def saved(md, unzipped, fmpy_walk) -> bytes:
    """The serialized state after K0 samples."""
    host = _started(md, unzipped, fmpy_walk, "saver")
    state = host.fmu.getFMUState()
    blob = bytes(host.fmu.serializeFMUState(state))
    host.fmu.freeFMUState(state)
    host.free()
    return blob


def _flip(blob: bytes, i: int) -> bytes:
    return blob[:i] + bytes([blob[i] ^ 0x01]) + blob[i + 1:]


@pytest.mark.parametrize("damage, word", [
    (lambda b: b[:-1], "truncated"),
    (lambda b: b[:HEADER.size + 10], "truncated"),
    (lambda b: b[:20], "too short"),
    (lambda b: b"", "too short"),
    (lambda b: _flip(b, len(b) - 5), "digest"),
    (lambda b: _flip(b, HEADER.size + 40), "digest"),
    (lambda b: _flip(b, 17), "format version"),
    (lambda b: b[:16] + b"\xff" * 12 + b[28:], "format version"),
])
def test_truncated_or_corrupted_state_bytes_are_rejected_and_the_state_is_unchanged(
        md, unzipped, fmpy_walk, saved, damage, word):
    host = _started(md, unzipped, fmpy_walk)
    _expect_rejected_state(host, damage(saved), word)
    _continues_unchanged(host, fmpy_walk)
    host.free()


def _set(path: str, value):
    def edit(doc):
        *parents, last = path.split(".")
        node = doc
        for p in parents:
            node = node[p]
        node[last] = value
    return edit


@pytest.mark.parametrize("edit, word", [
    (_set("layout", 2), "layout"),
    (_set("model", "Other"), "model"),
    (_set("context.k", -1), "context.k"),
    (_set("context.k", "120"), "context.k"),
    (_set("context.start_time", "nan"), "context.start_time"),
    (_set("context.parameters.com_height", "0.75"), "com_height"),
    (_set("context.parameters.gravity", 1e308), "gravity"),
    (_set("context.parameters.n_steps", 2**31 - 1), "n_steps"),
    (_set("context.outputs", [0.0]), "outputs"),
    (lambda doc: doc["context"]["outputs"].__setitem__(6, float("nan")), "com_ref_ax is not finite"),
    (_set("context.extra", 1), "unknown keys"),
    (_set("controller.k", 7), "controller does not match"),
    (_set("controller.landed.shape", [2, 3]), "controller.landed"),
    (_set("controller.landed", {"shape": [2, 14], "f8": "AAAA"}), "controller.landed"),
    (_set("controller.zmp", [0.0, 0.0]), "controller.zmp"),
    (_set("controller.warm", {"x": {"shape": [10 ** 9], "f8": ""}}), "controller.warm"),
])
def test_crafted_states_with_a_valid_digest_are_checked_field_by_field(
        md, unzipped, fmpy_walk, saved, edit, word):
    host = _started(md, unzipped, fmpy_walk)
    _expect_rejected_state(host, _reseal(saved, edit), word)
    _continues_unchanged(host, fmpy_walk)
    host.free()


def test_a_resealed_unchanged_state_restores_bit_for_bit(md, unzipped, fmpy_walk, saved):
    """The checks accept what serialization writes (the negative tests above reject for their edit)."""
    host = Host(md, unzipped, "fresh")
    host.initialize(n_steps=3)
    state = host.fmu.deserializeFMUState(_reseal(saved, lambda doc: None))
    host.fmu.setFMUState(state)
    host.fmu.freeFMUState(state)
    _continues_unchanged(host, fmpy_walk)
    host.free()


# ---------------------------------------------------------------------------
# item 6: time and lifecycle
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("t", [math.nan, math.inf, -math.inf])
def test_doStep_at_a_non_finite_time_is_discarded_and_the_state_unchanged(md, unzipped, fmpy_walk, t):
    host = _started(md, unzipped, fmpy_walk)
    host.set_state(fmpy_walk[0][K0])
    _expect_discard(host, t, DELTA, "currentCommunicationPoint", "state unchanged")
    _continues_unchanged(host, fmpy_walk)
    host.free()


def test_doStep_after_terminate_is_discarded_naming_terminate(md, unzipped, fmpy_walk):
    host = _started(md, unzipped, fmpy_walk)
    host.fmu.terminate()
    _expect_discard(host, K0 * DELTA, DELTA, "fmi2Terminate")
    before = host.read()
    _expect_discard(host, K0 * DELTA, DELTA, "fmi2Terminate")
    assert host.read() == before
    host.fmu.freeInstance()


def test_a_non_finite_start_time_fails_initialization(md, unzipped):
    host = Host(md, unzipped, "start")
    host.fmu.setupExperiment(startTime=math.nan)
    host.fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as exc:
        host.fmu.exitInitializationMode()
    assert exc.value.status == FMI_FATAL and "startTime" in host.log_text()
    host.free()


# ---------------------------------------------------------------------------
# item 4: invalid parameters fail exitInitializationMode (and the host survives it)
# ---------------------------------------------------------------------------
def _child(code: str, env: dict | None = None, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})})


def test_many_failed_initializations_in_one_process_neither_crash_nor_break_new_instances(fmu_path):
    """pythonfmu releases the slave's references once too often after an exception (five failed
    instances crashed the host before the slave balanced it)."""
    proc = _child(f"""
        import gc
        from fmpy import extract, read_model_description
        from fmpy.fmi1 import FMICallException
        from fmpy.fmi2 import FMU2Slave
        md = read_model_description({str(fmu_path)!r})
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        d = extract({str(fmu_path)!r})
        def new(name):
            f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="NonConvexISMPC", instanceName=name)
            f.instantiate()
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            return f
        reset = new("reset")
        for i in range(20):
            f = new(f"bad{{i}}")
            f.setReal([vr["com_height"]], [-1.0])
            try:
                f.exitInitializationMode()
            except FMICallException as e:
                assert e.status == 4, e.status
            f.terminate()
            f.freeInstance()
            reset.setReal([vr["gravity"]], [0.0])
            try:
                reset.exitInitializationMode()
            except FMICallException:
                pass
            reset.reset()
            reset.setupExperiment(startTime=0.0)
            reset.enterInitializationMode()
            gc.collect()
        reset.exitInitializationMode()
        reset.doStep(0.0, 0.01)
        good = new("good")
        good.exitInitializationMode()
        good.doStep(0.0, 0.01)
        print("qp_status", good.getInteger([vr["qp_status"]])[0])
        for f in (good, reset):
            f.terminate()
            f.freeInstance()
        gc.collect()
        print("survived")
    """)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "qp_status 0" in proc.stdout and "survived" in proc.stdout


def _scenario(tmp_path: Path, params: str = "", duration: float = 0.05) -> Path:
    sc = tmp_path / "sc.toml"
    sc.write_text(f'name = "tiny"\nduration = {duration}\n[params]\n{params}\n')
    return sc


def test_cli_exits_2_naming_a_parameter_the_fmu_rejects(fmu_path, tmp_path):
    sc = _scenario(tmp_path, 'qp_solver = "bogus"')
    proc = _child(f"""
        from cosim.cli import main
        raise SystemExit(main(["run", {str(sc)!r}, "--fmu", {str(fmu_path)!r}, "--no-plots",
                               "--out", {str(tmp_path / "out")!r}]))
    """)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "qp_solver" in proc.stderr and "bogus" in proc.stderr and "rerun with logging" not in proc.stderr


# ---------------------------------------------------------------------------
# item 5: huge finite inputs and parameters are rejected naming them, the state unchanged
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("values, word", [
    ({"com_x": 1e308}, "com_x"),
    ({"com_y": -1e308}, "com_y"),
    ({"com_vx": 1e308}, "com_vx"),
    ({"com_vy": 101.0}, "com_vy"),
    ({"zmp_x": -1e308}, "zmp_x"),
    ({"zmp_y": 1e7}, "zmp_y"),
    ({"com_z": 1e308}, "com_z"),
    ({"obstacle1_active": True, "obstacle1_x": 1e15, "obstacle1_y": 0.0, "obstacle1_size_x": 0.04,
      "obstacle1_size_y": 0.07}, "obstacle1_x"),
    ({"obstacle3_active": True, "obstacle3_x": 0.5, "obstacle3_y": 0.0, "obstacle3_size_x": 0.04,
      "obstacle3_size_y": 1e308}, "obstacle3_size_y"),
])
def test_huge_inputs_are_discarded_naming_the_input_and_the_run_goes_on_unchanged(
        md, unzipped, fmpy_walk, values, word):
    host = _started(md, unzipped, fmpy_walk)
    host.set_state(fmpy_walk[0][K0])
    host.set(**values)
    _expect_discard(host, K0 * DELTA, DELTA, word, "outside the accepted range", "state unchanged")
    host.set(obstacle1_active=False, obstacle3_active=False)
    _continues_unchanged(host, fmpy_walk)
    host.free()


def test_inputs_at_the_limits_give_finite_outputs(md, unzipped):
    host = Host(md, unzipped, "edge")
    host.initialize()
    w = ports.WORLD
    host.set(com_x=w, com_y=-w, com_z=w, com_vx=100.0, com_vy=-100.0, com_vz=100.0, zmp_x=-w, zmp_y=w,
             obstacle1_active=True, obstacle1_x=w, obstacle1_y=-w, obstacle1_size_x=100.0, obstacle1_size_y=100.0)
    host.fmu.doStep(0.0, DELTA)
    out = host.read()
    assert all(math.isfinite(v) for v in out.values()), [k for k, v in out.items() if not math.isfinite(v)]
    host.free()


@pytest.mark.parametrize("parameters, word", [
    ({"gravity": 1e308}, "gravity"),
    ({"com_height": 1e-300}, "com_height"),
    ({"foot_length": 1e308}, "foot_length"),
    ({"kar_x": 1e308}, "kar_x"),
    ({"footprint_y": 1e308}, "footprint_y"),
    ({"stride_x": 1e308}, "stride_x"),
    ({"initial_left_foot_x": 1e308}, "initial_left_foot_x"),
    ({"initial_right_foot_y": -1e308}, "initial_right_foot_y"),
    ({"step_duration": 1e308, "double_support_duration": 0.3}, "step_duration"),
    ({"footstep_weight": 1e300}, "footstep_weight"),
])
def test_huge_parameters_fail_initialization_naming_the_parameter(md, unzipped, parameters, word):
    host = Host(md, unzipped, "huge")
    _expect_failed_initialization(host, word, "outside the accepted range", **parameters)
    host.free()


@pytest.mark.parametrize("parameters", [
    {"gravity": 100.0, "com_height": 0.1},
    {"gravity": 0.1, "com_height": 10.0},
    {"footstep_weight": 1e12, "fallback_slack_weight": 1e12, "zmp_centering_weight": 1e12},
    {"kar_x": 10.0, "kar_y": 10.0, "foot_length": 10.0, "foot_width": 10.0, "footprint_x": 10.0,
     "footprint_y": 10.0, "step_height": 10.0, "stride_x": 10.0},
    {"initial_left_foot_x": 1e6, "initial_right_foot_x": 1e6, "initial_left_foot_y": -1e6,
     "initial_right_foot_y": -1e6},
])
def test_parameters_at_the_limits_initialize_and_step_with_finite_outputs(md, unzipped, parameters):
    host = Host(md, unzipped, "edge")
    host.initialize(n_steps=2, **parameters)
    for k in range(5):
        host.fmu.doStep(k * DELTA, DELTA)
    out = host.read()
    assert all(math.isfinite(v) for v in out.values()), [k for k, v in out.items() if not math.isfinite(v)]
    host.free()


# ---------------------------------------------------------------------------
# item 3: bounded problem sizes, plan_file only a regular file of a sane size
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("parameters, words", [
    ({"sampling_time": 1e-4}, ("preview_horizon", "sampling_time", "1000")),
    ({"sampling_time": 1e-3, "preview_horizon": 1.5, "control_horizon": 1.2}, ("preview_horizon", "1500")),
    ({"n_steps": 2**31 - 1}, ("n_steps", str(ports.MAX_PLAN_STEPS))),
])
def test_unbounded_sizes_fail_initialization_at_once_naming_the_parameter_and_the_limit(
        md, unzipped, parameters, words):
    host = Host(md, unzipped, "size")
    t0 = time.perf_counter()
    _expect_failed_initialization(host, *words, **parameters)
    assert time.perf_counter() - t0 < 2.0
    host.free()


def test_the_longest_accepted_plan_initializes_and_steps(md, unzipped):
    host = Host(md, unzipped, "long")
    host.initialize(n_steps=ports.MAX_PLAN_STEPS)
    for k in range(3):
        host.fmu.doStep(k * DELTA, DELTA)
    assert host.read()["qp_status"] == ports.QPStatus.optimal
    host.free()


def test_a_plan_file_that_is_a_fifo_is_refused_without_blocking(md, unzipped, tmp_path):
    fifo = tmp_path / "plan.fifo"
    os.mkfifo(fifo)

    def unblock() -> None:  # had the FMU blocked on the FIFO, this would let it go on (and the test fail)
        time.sleep(5.0)
        with open(fifo, "w") as f:
            f.write("[]")

    threading.Thread(target=unblock, daemon=True).start()
    host = Host(md, unzipped, "fifo")
    t0 = time.perf_counter()
    _expect_failed_initialization(host, "plan_file", "not a regular file", plan_file=str(fifo))
    assert time.perf_counter() - t0 < 2.0
    host.free()


def test_plan_files_beyond_the_size_limits_are_refused(md, unzipped, tmp_path):
    big = tmp_path / "big.json"
    with open(big, "wb") as f:
        f.truncate(ports.MAX_PLAN_FILE_BYTES + 1)  # sparse: nothing is written
    host = Host(md, unzipped, "big")
    _expect_failed_initialization(host, "plan_file", "bytes", plan_file=str(big))
    host.free()
    many = tmp_path / "many.json"
    n = ports.MAX_PLAN_STEPS + 1
    many.write_text(json.dumps([{"x": 0.1 * i, "y": 0.1 if i % 2 else -0.1, "foot": "left" if i % 2 else "right"}
                                for i in range(n)]))
    host = Host(md, unzipped, "many")
    _expect_failed_initialization(host, "plan_file", f"{n} footsteps", plan_file=str(many))
    host.free()
    far = tmp_path / "far.json"
    far.write_text(json.dumps([{"x": 1e15, "y": -0.1, "foot": "right"}]))
    host = Host(md, unzipped, "far")
    _expect_failed_initialization(host, "plan_file", "footstep 1: x", plan_file=str(far))
    host.free()


# ---------------------------------------------------------------------------
# item 1: resource paths pythonfmu 0.7 cannot open never crash our host
# ---------------------------------------------------------------------------
_LOAD_AND_STEP = """
    from cosim.fmu_host import FMUComponent, FMUError
    try:
        with FMUComponent({fmu!r}) as c:
            c.initialize()
            c.do_step(0.0, 0.01)
        print("stepped")
    except FMUError as e:
        print("FMUError:", e)
"""


@pytest.mark.parametrize("folder", ["wïth_umlaut", "a+b", "at@sign"])
def test_fmu_host_loads_under_a_tmpdir_pythonfmu_cannot_open_and_leaves_nothing_behind(fmu_path, tmp_path, folder):
    tmpdir = tmp_path / folder
    tmpdir.mkdir()
    proc = _child(_LOAD_AND_STEP.format(fmu=str(fmu_path)), env={"TMPDIR": str(tmpdir)})
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert "stepped" in proc.stdout
    assert list(tmpdir.iterdir()) == []


def test_fmu_host_refuses_an_fmu_without_its_slave_instead_of_crashing(fmu_path, tmp_path):
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            if item.filename != "resources/nonconvex_ismpc_fmu_slave.py":
                dst.writestr(item, src.read(item))
    proc = _child(_LOAD_AND_STEP.format(fmu=str(broken)))
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert "FMUError:" in proc.stdout and "nonconvex_ismpc_fmu_slave.py" in proc.stdout


def test_cli_runs_under_a_non_ascii_tmpdir_and_leaves_nothing_behind(fmu_path, tmp_path):
    tmpdir = tmp_path / "wïth_umlaut"
    tmpdir.mkdir()
    sc = tmp_path / "sc.toml"
    sc.write_text('name = "tiny"\nduration = 0.05\n[walk]\nfootsteps = [[0.2, -0.1, "right"]]\n')
    proc = _child(f"""
        from cosim.cli import main
        raise SystemExit(main(["run", {str(sc)!r}, "--fmu", {str(fmu_path)!r}, "--no-plots",
                               "--out", {str(tmp_path / "out")!r}]))
    """, env={"TMPDIR": str(tmpdir)})
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert list(tmpdir.iterdir()) == []
