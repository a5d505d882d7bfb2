"""ismpc-cosim sweep (issue 15): the bisection, the engines, --resume, the outputs, the CLI.

Real co-simulations (the LIP plant through the FMU, coarse tolerance, 4 directions) for the
sweep itself and the engine identity; a synthetic run function (recovered iff the impulse is at
most a known threshold of the direction) where the claim is about the driver, so that its
answer is known independently of the gait generator.
"""

from __future__ import annotations

import functools
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cosim.cli import main
from cosim.scenario import load_scenario
from cosim.sweep import (MAX_DOUBLINGS, Bracket, SweepConfig, SweepError, directions_deg, first_probe, push_impulse,
                         ratios, sweep)
from cosim.sweep_engines import LocalEngine
from cosim.sweep_run import RunSpec
from sweep_fakes import (kill_worker_once_then_run, raise_error, segfault_always, segfault_once, synthetic_run,
                         threshold_Ns)

ROOT = Path(__file__).resolve().parents[1]


class ThreadEngine:
    """The engine interface in this process (threads): for the driver's own logic, where a
    process per run would only add its start-up to the test's time."""

    name, workers = "threads", 2

    def __init__(self, run_fn=synthetic_run):
        self._pool = ThreadPoolExecutor(self.workers)
        self._run_fn = run_fn

    def submit(self, spec):
        return self._pool.submit(self._run_fn, spec)

    wait = staticmethod(LocalEngine.wait)
    result = staticmethod(LocalEngine.result)

    def abort(self):
        self._pool.shutdown(cancel_futures=True)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("push_recovery")


@pytest.fixture(scope="module")
def fmu_path():
    from cosim.fmu_host import ensure_fmu

    return str(ensure_fmu())


def _records(out: Path) -> list[dict]:
    return [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines() if x.strip()]


# -- the bisection -------------------------------------------------------------------------------
def _bisect(threshold: float, first: float, tol: float) -> Bracket:
    b = Bracket("standard", 0.0, first, tol)
    while (imp := b.next_impulse()) is not None:
        b.record(imp, imp <= threshold)
    return b


@given(data=st.data(), tol=st.sampled_from([0.25, 0.5, 1.0, 4.0]))
def test_the_bracket_holds_the_threshold_and_is_at_most_the_tolerance_wide(data, tol):
    first = first_probe(16.8, tol)
    cap = first * 2.0**MAX_DOUBLINGS
    # thresholds at and around the bounds: 0, below / at / above the first probe and the cap
    threshold = data.draw(st.one_of(st.sampled_from([0.0, tol, first, first - 1e-9, first + 1e-9, cap - 1e-9]),
                                    st.floats(0.0, cap - 1e-6)))
    b = _bisect(threshold, first, tol)
    assert b.ok <= threshold < b.fail
    assert b.fail - b.ok <= tol * (1 + 1e-9)
    # growth: doublings until a failure; then halvings of a bracket that started first * 2^n wide
    n_up = 0 if threshold < first else math.floor(math.log2(threshold / first)) + 1
    width = first * 2.0 ** max(n_up - 1, 0)
    assert b.runs == n_up + 1 + math.ceil(math.log2(width / tol) - 1e-9)


def test_a_bracket_that_never_fails_stops_at_the_cap():
    b = _bisect(math.inf, 4.0, 0.5)
    assert b.fail is None and b.ok == 4.0 * 2.0**MAX_DOUBLINGS and b.runs == MAX_DOUBLINGS + 1


@pytest.mark.parametrize("impulse,tol,expected",
                         [(16.8, 0.5, 16.0), (16.0, 0.5, 16.0), (0.3, 0.5, 0.5), (1.0, 0.4, 0.8)])
def test_the_first_probe_is_the_largest_tolerance_power_of_two_not_above_the_push(impulse, tol, expected):
    assert first_probe(impulse, tol) == pytest.approx(expected)


def test_the_sector_is_the_directions_within_45_deg_of_the_push_and_its_ratio_that_of_the_sums(scenario):
    d = directions_deg(16)
    res = [{"variant": v, "direction_deg": x, "max_impulse_Ns": (2.0 if v == "nonconvex" else 1.0) * (1 + i)}
           for i, x in enumerate(d) for v in ("standard", "nonconvex")]
    push = math.degrees(math.atan2(*scenario.pushes[0].force[1::-1]))  # 53.47 deg
    r = ratios(res, push)["nonconvex"]
    assert r["sector_directions_deg"] == [x for x in d if abs(x - push) <= 45.0]
    assert r["sector_directions_deg"] == [22.5, 45.0, 67.5, 90.0]
    assert r["sector"] == pytest.approx(2.0) and set(r["per_direction"].values()) == {2.0}


# -- the local engine ----------------------------------------------------------------------------
def test_a_crashed_run_is_retried_once_then_recorded_as_failed_with_its_reason(scenario, tmp_path):
    # tolerance 16: one run per sweep (the first probe, 16 N s, fails: the bracket [0, 16] is done)
    cfg = SweepConfig(scenario, plant="lip", directions=1, variants=[("standard", False)], tolerance_Ns=16.0,
                      fmu_path="unused")
    once = sweep(cfg, LocalEngine(2, functools.partial(segfault_once, str(tmp_path))), tmp_path / "once",
                 progress=False, plot=False)
    recs = _records(tmp_path / "once")
    assert all(r["attempts"] == 2 and "SIGSEGV" in r["retried_after"][0] for r in recs)
    assert once["runs_retried"] == len(recs) and not once["failed_runs"]
    assert once["results"][0]["bracket"][0] <= threshold_Ns(0.0) < once["results"][0]["bracket"][1]
    always = sweep(cfg, LocalEngine(1, segfault_always), tmp_path / "always", progress=False, plot=False)
    (rec,) = _records(tmp_path / "always")[:1]
    assert rec["attempts"] == 2 and "SIGSEGV" in rec["failed"] and rec["recovered"] is False
    assert always["results"][0]["failed_runs"] == always["results"][0]["runs"]
    error = sweep(cfg, LocalEngine(1, raise_error), tmp_path / "error", progress=False, plot=False)
    rec = _records(tmp_path / "error")[0]
    assert rec["attempts"] == 1 and "a bug in the run" in rec["failed"]  # an exception is not retried
    assert error["failed_runs"][0]["key"] == rec["key"]


def test_resume_runs_nothing_twice(scenario, tmp_path):
    cfg = SweepConfig(scenario, plant="lip", directions=4, variants=[("standard", False), ("nonconvex", False)],
                      tolerance_Ns=0.5, fmu_path="unused")
    full = sweep(cfg, ThreadEngine(), tmp_path, progress=False, plot=False)
    recs = _records(tmp_path)
    assert full["runs_executed"] == len(recs) == sum(r["runs"] for r in full["results"])
    again = sweep(cfg, ThreadEngine(), tmp_path, resume=True, progress=False, plot=False)
    assert again["runs_executed"] == 0 and again["runs_resumed"] == len(recs)
    assert again["results"] == full["results"]
    kept = len(recs) // 3  # as after an interruption, with a line cut short
    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs[:kept]) + '{"key": "stan')
    part = sweep(cfg, ThreadEngine(), tmp_path, resume=True, progress=False, plot=False)
    keys = [r["key"] for r in _records(tmp_path)[: kept + 1000] if "recovered" in r]
    assert part["runs_executed"] == len(recs) - kept and part["runs_resumed"] == kept
    assert len(keys) == len(set(keys)) == len(recs) and part["results"] == full["results"]
    for r in full["results"]:
        assert r["bracket"][0] <= threshold_Ns(r["direction_deg"]) < r["bracket"][1]


def test_resume_refuses_a_folder_of_another_sweep(scenario, tmp_path):
    cfg = SweepConfig(scenario, plant="lip", directions=1, variants=[("standard", False)], fmu_path="unused")
    sweep(cfg, ThreadEngine(), tmp_path, progress=False, plot=False)
    other = SweepConfig(scenario, plant="dart", directions=1, variants=[("standard", False)], fmu_path="unused")
    with pytest.raises(SweepError, match="another sweep"):
        sweep(other, ThreadEngine(), tmp_path, resume=True, progress=False, plot=False)


# -- real sweeps: the LIP plant through the FMU ------------------------------------------------
@pytest.fixture(scope="module")
def lip_sweep(scenario, fmu_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("lip_sweep")
    # one variant (the ratios are the synthetic test's): 4 directions x 2 runs
    cfg = SweepConfig(scenario, plant="lip", directions=4, variants=[("nonconvex", False)], tolerance_Ns=8.0,
                      fmu_path=fmu_path)
    return cfg, out, sweep(cfg, LocalEngine(2), out, progress=False)


def test_a_4_direction_lip_sweep_brackets_every_envelope_between_runs_that_say_so(lip_sweep):
    cfg, out, s = lip_sweep
    recs = {r["key"]: r for r in _records(out)}
    assert s["plant"] == "lip" and s["criterion"].startswith("lip:") and s["engine"] == "local"
    assert s["push"] == {"time": 4.0, "duration": 0.1, "body": "torso",
                         "scenario_impulse_Ns": push_impulse(cfg.scenario),
                         "scenario_direction_deg": pytest.approx(53.47, abs=0.01)}
    assert len(s["results"]) == 4 and not s["failed_runs"]
    for r in s["results"]:
        ok, fail = r["bracket"]
        assert fail is not None and fail - ok <= 8.0 and r["max_impulse_Ns"] == ok
        if ok > 0:
            assert recs[f"{r['variant']}|{r['direction_deg']:.6f}|{ok:.9f}"]["recovered"] is True
        failed = recs[f"{r['variant']}|{r['direction_deg']:.6f}|{fail:.9f}"]
        assert failed["recovered"] is False and failed["qp_infeasible_after_push"] > 0
    assert all(r["qp_infeasible_after_push"] == 0 for r in recs.values() if r["recovered"])
    rows = (out / "sweep.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[0].startswith("direction_deg,variant,max_impulse_Ns")
    assert (out / "envelope.png").stat().st_size > 10_000
    assert s["ratios"] == {}  # no standard to compare with


def test_the_dask_engine_retries_a_task_whose_worker_died_and_gives_the_local_results(lip_sweep, tmp_path):
    distributed = pytest.importorskip("distributed")
    from cosim.sweep_engines import DaskEngine

    cfg, _, local = lip_sweep
    target = RunSpec(cfg.scenario, "lip", "nonconvex", False, 90.0, cfg.first_Ns, cfg.fmu_path).key()
    run_fn = functools.partial(kill_worker_once_then_run, str(tmp_path), target)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        engine = DaskEngine(client, run_fn=run_fn)
        s = sweep(cfg, engine, tmp_path / "out", progress=False, plot=False)
    recs = {r["key"]: r for r in _records(tmp_path / "out")}
    assert (tmp_path / "killed").exists()
    assert recs[target]["attempts"] == 2 and recs[target]["pid"] != int((tmp_path / "killed").read_text())
    # the scheduler re-runs every task the dead worker held (the target, and any queued on it)
    assert s["engine"] == "dask" and s["workers"] == 2 and s["runs_retried"] >= 1 and not s["failed_runs"]
    assert s["runs_retried"] == sum(r["attempts"] - 1 for r in recs.values())
    assert s["results"] == local["results"]
    assert s["ratios"] == local["ratios"]


# -- the command line ----------------------------------------------------------------------------
@pytest.mark.parametrize("args,message", [
    (["--directions", "0"], "--directions"), (["--directions", "x"], "--directions"),
    (["--tolerance", "-1"], "--tolerance"), (["--tolerance", "nan"], "--tolerance"),
    (["--variants", "standard,bogus"], "--variants"), (["--variants", "standard", "--timing"], "--timing"),
    (["--workers", "0"], "--workers"), (["--scheduler", "localhost:8786"], "--scheduler"),
    (["--plant", "moon"], "--plant"), (["--workers", "2", "--scheduler", "tcp://h:1"], "not allowed with"),
])  # fmt: skip
def test_bad_arguments_exit_2_with_a_message(args, message, capsys, tmp_path):
    try:
        code = main(["sweep", "push_recovery", "--out", str(tmp_path), *args])
    except SystemExit as e:  # argparse's own checks
        code = e.code
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "runs.jsonl").exists()  # nothing ran


def test_a_scenario_without_a_push_exits_2(capsys, tmp_path):
    f = tmp_path / "walk.toml"
    f.write_text('duration = 3.0\n[walk]\nn_steps = 2\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    assert "has no [[push]]" in capsys.readouterr().err


def test_ctrl_c_stops_cleanly_and_keeps_the_finished_runs(tmp_path):
    """Ctrl-C (SIGINT to the process group) during a sweep whose runs take 0.4 s: exit 130, the
    finished runs as whole lines, none of the run processes left alive."""
    pids = tmp_path / "pids"
    pids.mkdir()
    script = textwrap.dedent(f"""
        import functools, sys
        sys.path[:0] = [{str(ROOT)!r}, {str(Path(__file__).parent)!r}]
        import sweep_fakes
        from cosim.scenario import load_scenario
        from cosim.sweep import SweepConfig, SweepInterrupted, sweep
        from cosim.sweep_engines import LocalEngine
        if __name__ == "__main__":
            cfg = SweepConfig(load_scenario("push_recovery"), plant="lip", directions=16, fmu_path="unused")
            run = functools.partial(sweep_fakes.slow_synthetic_run, {str(pids)!r})
            try:
                sweep(cfg, LocalEngine(2, run), {str(tmp_path)!r}, progress=False, plot=False)
            except SweepInterrupted as e:
                print(e, file=sys.stderr)
                sys.exit(130)
    """)
    # SIGINT back to its default in the child: an ignored SIGINT is inherited through exec, and
    # Python then installs no KeyboardInterrupt handler. A shell ignores SIGINT in the jobs it
    # starts in the background (`pytest &`), so the suite run that way would not see Ctrl-C
    p = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    runs = tmp_path / "runs.jsonl"
    for _ in range(600):  # wait for finished runs and a run in flight (startup under load takes seconds)
        done = runs.read_text().count("\n") if runs.exists() else 0
        if done >= 2 and len(list(pids.iterdir())) > done:
            break
        subprocess.run(["sleep", "0.1"])
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130 and "--resume" in err, err
    lines = runs.read_text().splitlines()
    assert 2 <= len(lines) < 16 * 2 * 6 and all(json.loads(x)["recovered"] in (True, False) for x in lines)
    started = [int(f.name) for f in pids.iterdir()]
    assert len(started) > len(lines), (started, lines)  # some runs were running when it stopped ...
    for pid in started:  # ... and none of them is left
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
