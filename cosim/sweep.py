"""Robustness envelope: the largest push each variant recovers, in every direction.

For each (direction, variant) a :class:`Bracket` bisects the push's impulse [N s]: it starts at
``[0, first]`` (0 is taken as recovered: it is the unpushed walk), doubles the upper end while
it is recovered, then halves the bracket until it is at most ``tolerance`` wide. The runs of one
bracket are sequential (each needs the previous one's answer); those of different brackets run
concurrently on an engine (:mod:`cosim.sweep_engines`): at most one run per bracket is in flight.

The first probe is the largest ``tolerance * 2^n`` not above the scenario's own push impulse,
so that the bisection of ``[0, first]`` ends exactly at the tolerance (no extra run for a
remainder); the recorded bracket is the impulses of the last recovered and the first failed run.

Every finished run is appended to ``DIR/runs.jsonl`` as it arrives; ``resume=True`` replays the
brackets against those records and runs only what is missing. :func:`sweep` writes
``sweep.json``, ``sweep.csv`` and ``envelope.png`` (:mod:`cosim.sweep_plot`).
"""

from __future__ import annotations

import csv
import json
import math
import time
from concurrent.futures import FIRST_COMPLETED
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from .scenario import Scenario
from .sweep_run import CRITERIA, PLANTS, RunSpec, run_key

#: doublings of the first probe after which a bracket that never failed stops (recorded as
#: ``bracket = [ok, None]``): 2^8 times the scenario's push is far beyond any humanoid
MAX_DOUBLINGS = 8
#: half-width of the sector around the push's own direction over which ``ratios`` are averaged [deg]
SECTOR_HALF_WIDTH_DEG = 45.0
RUNS_FILE = "runs.jsonl"


class SweepError(ValueError):
    """A sweep that cannot start as asked (the message says what to change)."""


class SweepInterrupted(RuntimeError):
    """The sweep was stopped (Ctrl-C); the finished runs are in ``runs.jsonl``."""


def push_impulse(scenario: Scenario) -> float:
    """|force| x duration of the scenario's first push [N s]."""
    if not scenario.pushes:
        raise SweepError(f"scenario {scenario.name!r} has no [[push]]: the sweep turns and resizes its first push")
    p = scenario.pushes[0]
    return math.hypot(*p.force) * p.duration


def first_probe(impulse_Ns: float, tolerance_Ns: float) -> float:
    """The largest ``tolerance * 2^n`` (n >= 0) not above ``impulse_Ns`` [N s]."""
    n = max(0, math.floor(math.log2(impulse_Ns / tolerance_Ns))) if impulse_Ns > tolerance_Ns else 0
    return tolerance_Ns * 2.0**n


def directions_deg(n: int, offset_deg: float = 0.0) -> list[float]:
    """``n`` equally spaced push directions [deg] from ``offset_deg`` (0: +x, forward),
    counter-clockwise."""
    return [(offset_deg + 360.0 * i / n) % 360.0 for i in range(n)]


def angle_between_deg(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


@dataclass
class Bracket:
    """The bisection of one (direction, variant): ``ok`` recovered, ``fail`` not (None: not yet)."""

    variant: str
    direction_deg: float
    first_Ns: float
    tolerance_Ns: float
    ok: float = 0.0
    fail: float | None = None
    runs: int = 0
    failed_runs: int = 0  # runs that crashed or raised (counted as not recovered)

    def next_impulse(self) -> float | None:
        """The impulse to try next [N s], or None when the bracket is done."""
        if self.fail is None:
            if self.ok >= self.first_Ns * 2.0**MAX_DOUBLINGS:
                return None
            return self.first_Ns if self.ok == 0.0 else 2.0 * self.ok
        if self.fail - self.ok <= self.tolerance_Ns * (1.0 + 1e-9):
            return None
        return 0.5 * (self.ok + self.fail)

    def record(self, impulse: float, recovered: bool) -> None:
        self.runs += 1
        if recovered:
            self.ok = max(self.ok, impulse)
        else:
            self.fail = impulse if self.fail is None else min(self.fail, impulse)

    def result(self) -> dict[str, Any]:
        return {"direction_deg": self.direction_deg, "variant": self.variant, "max_impulse_Ns": self.ok,
                "bracket": [self.ok, self.fail], "runs": self.runs, "failed_runs": self.failed_runs}


@dataclass
class SweepConfig:
    """What one sweep computes (the engine and the output folder aside)."""

    scenario: Scenario
    plant: str = "dart"
    directions: int = 16
    variants: Sequence[tuple[str, bool]] = (("standard", False), ("nonconvex", False))
    tolerance_Ns: float = 0.5
    fmu_path: str = ""
    #: the first direction [deg] (library use, e.g. the scenario's own push direction; the
    #: command line's directions start at 0)
    offset_deg: float = 0.0
    first_Ns: float = field(init=False)

    def __post_init__(self) -> None:
        if self.plant not in PLANTS:
            raise SweepError(f"--plant: must be one of {', '.join(PLANTS)}, got {self.plant!r}")
        if isinstance(self.directions, bool) or not isinstance(self.directions, int) or not 1 <= self.directions <= 360:
            raise SweepError(f"--directions: must be an integer in 1..360, got {self.directions!r}")
        t = self.tolerance_Ns
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not (math.isfinite(t) and t > 0.0):
            raise SweepError(f"--tolerance: must be a finite impulse > 0 [N s], got {t!r}")
        if not self.variants:
            raise SweepError("--variants: no variant to sweep")
        self.first_Ns = first_probe(push_impulse(self.scenario), float(t))

    def variant_names(self) -> list[str]:
        return [m + ("+timing" if tm else "") for m, tm in self.variants]

    def spec(self, variant: tuple[str, bool], direction: float, impulse: float) -> RunSpec:
        return RunSpec(self.scenario, self.plant, variant[0], variant[1], direction, impulse, self.fmu_path)


def load_records(path: Path, cfg: SweepConfig) -> dict[str, dict[str, Any]]:
    """The runs recorded in ``path`` (``runs.jsonl``) by key; a record of another sweep (scenario,
    plant or push) is an error, so that ``--resume`` never mixes two sweeps."""
    recs: dict[str, dict[str, Any]] = {}
    if not path.is_file():
        return recs
    push = cfg.scenario.pushes[0]
    for i, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            r = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut short by an interruption: that run is simply redone
        p = r.get("push", {})
        if (r.get("scenario") != cfg.scenario.name or r.get("plant") != cfg.plant
                or not math.isclose(p.get("time", math.nan), push.time) or p.get("body") != push.body
                or not math.isclose(p.get("duration", math.nan), push.duration)):
            raise SweepError(f"--resume: {path} line {i} is a run of another sweep (scenario {r.get('scenario')!r}, "
                             f"plant {r.get('plant')!r}); use another --out")
        recs[r["key"]] = r
    return recs


def sweep(cfg: SweepConfig, engine: Any, out_dir: str | Path, resume: bool = False,
          progress: bool = True, plot: bool = True) -> dict[str, Any]:
    """Run the sweep on ``engine`` and write ``sweep.json``, ``sweep.csv``, ``runs.jsonl`` and
    ``envelope.png`` in ``out_dir``; return the content of ``sweep.json``.

    Raises :class:`SweepInterrupted` on Ctrl-C (after stopping the engine's runs).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs_path = out / RUNS_FILE
    cache = load_records(runs_path, cfg) if resume else {}
    # the file holds whole records only: a line cut short by an interruption would glue itself to
    # the next record appended
    runs_path.write_text("".join(json.dumps(r) + "\n" for r in cache.values()))
    wall0 = time.perf_counter()
    names = cfg.variant_names()
    brackets = [(Bracket(name, d, cfg.first_Ns, cfg.tolerance_Ns), v)
                for d in directions_deg(cfg.directions, cfg.offset_deg) for v, name in zip(cfg.variants, names)]
    bar = _bar(brackets, cfg, progress)
    counts = {"executed": 0, "resumed": 0, "retried": 0}
    failed: list[dict[str, Any]] = []
    in_flight: dict[Any, tuple[Bracket, float]] = {}

    def apply(b: Bracket, impulse: float, rec: dict[str, Any]) -> None:
        b.record(impulse, bool(rec.get("recovered")))
        if rec.get("failed") or rec.get("error"):
            b.failed_runs += 1
            failed.append({k: rec.get(k) for k in ("key", "failed", "error", "attempts")})

    def advance(b: Bracket, v: tuple[str, bool]) -> None:
        while (imp := b.next_impulse()) is not None:
            rec = cache.get(run_key(b.variant, b.direction_deg, imp))
            if rec is None:
                in_flight[engine.submit(cfg.spec(v, b.direction_deg, imp))] = (b, imp)
                return
            apply(b, imp, rec)
            counts["resumed"] += 1
            _tick(bar, brackets)

    variant_of = {id(b): v for b, v in brackets}
    with runs_path.open("a") as log:
        try:
            for b, v in brackets:
                advance(b, v)
            while in_flight:
                done, _ = engine.wait(list(in_flight), return_when=FIRST_COMPLETED)
                for h in done:
                    b, imp = in_flight.pop(h)
                    rec = engine.result(h)
                    log.write(json.dumps(rec) + "\n")
                    log.flush()
                    counts["executed"] += 1
                    counts["retried"] += int(rec.get("attempts", 1)) - 1
                    apply(b, imp, rec)
                    _tick(bar, brackets)
                    advance(b, variant_of[id(b)])
        except KeyboardInterrupt:
            engine.abort()
            raise SweepInterrupted(f"interrupted: {counts['executed']} new run(s) recorded in {runs_path}; "
                                   f"run again with --resume to continue") from None
        finally:
            if bar is not None:
                bar.close()
    results = [b.result() for b, _ in brackets]
    push = cfg.scenario.pushes[0]
    summary = {
        "scenario": cfg.scenario.name,
        "plant": cfg.plant,
        "push": {"time": push.time, "duration": push.duration, "body": push.body,
                 "scenario_impulse_Ns": push_impulse(cfg.scenario),
                 "scenario_direction_deg": push_direction_deg(cfg.scenario)},
        "criterion": CRITERIA[cfg.plant],
        "directions": cfg.directions,
        "offset_deg": cfg.offset_deg,
        "variants": cfg.variant_names(),
        "tolerance_Ns": cfg.tolerance_Ns,
        "first_probe_Ns": cfg.first_Ns,
        "results": results,
        "ratios": ratios(results, push_direction_deg(cfg.scenario)),
        "runs_executed": counts["executed"],
        "runs_resumed": counts["resumed"],
        "runs_retried": counts["retried"],
        "failed_runs": failed,
        "wall_s": time.perf_counter() - wall0,
        "engine": engine.name,
        "workers": engine.workers,
    }
    (out / "sweep.json").write_text(json.dumps(summary, indent=2))
    write_csv(out / "sweep.csv", results, summary["ratios"])
    if plot:
        from .sweep_plot import envelope_plot

        summary["plot"] = str(envelope_plot(summary, cfg.scenario, out / "envelope.png"))
    return summary


def push_direction_deg(scenario: Scenario) -> float:
    """Direction of the scenario's own first push in the world xy-plane [deg, 0..360)."""
    f = scenario.pushes[0].force
    return math.degrees(math.atan2(f[1], f[0])) % 360.0


def ratios(results: list[dict[str, Any]], push_deg: float) -> dict[str, Any]:
    """Each variant's largest impulse over standard's: per direction, and over the sector of
    directions within 45 deg of the push's own direction (the ratio of the sums, i.e. of the
    mean envelopes there). None where standard's is 0 or standard was not swept."""
    by = {(r["variant"], r["direction_deg"]): r["max_impulse_Ns"] for r in results}
    dirs = sorted({r["direction_deg"] for r in results})
    sector = [d for d in dirs if angle_between_deg(d, push_deg) <= SECTOR_HALF_WIDTH_DEG + 1e-9]
    out: dict[str, Any] = {}
    if not any(v == "standard" for v, _ in by):
        return out
    for v in dict.fromkeys(r["variant"] for r in results):
        if v == "standard":
            continue
        per = {f"{d:g}": _ratio(by[(v, d)], by[("standard", d)]) for d in dirs}
        num = sum(by[(v, d)] for d in sector)
        den = sum(by[("standard", d)] for d in sector)
        out[v] = {"per_direction": per, "sector": _ratio(num, den), "sector_directions_deg": sector}
    return out


def _ratio(a: float, b: float) -> float | None:
    return a / b if b > 0.0 else None


def write_csv(path: Path, results: list[dict[str, Any]], rat: dict[str, Any]) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["direction_deg", "variant", "max_impulse_Ns", "bracket_ok_Ns", "bracket_fail_Ns", "runs",
                    "failed_runs", "ratio_to_standard"])
        for r in results:
            ratio = rat.get(r["variant"], {}).get("per_direction", {}).get(f"{r['direction_deg']:g}")
            w.writerow([f"{r['direction_deg']:g}", r["variant"], r["max_impulse_Ns"], r["bracket"][0],
                        "" if r["bracket"][1] is None else r["bracket"][1], r["runs"], r["failed_runs"],
                        "" if ratio is None else f"{ratio:.4f}"])


def _expected_runs(b: Bracket) -> int:
    """Runs a bracket will have taken: its own so far plus the halvings still to do (an estimate
    while it is growing: it assumes the next probe fails)."""
    hi = b.fail if b.fail is not None else (b.first_Ns if b.ok == 0.0 else 2.0 * b.ok)
    width = hi - b.ok
    more = 0 if b.fail is not None else 1
    return b.runs + more + max(0, math.ceil(math.log2(width / b.tolerance_Ns) - 1e-9))


def _bar(brackets: list[tuple[Bracket, Any]], cfg: SweepConfig, on: bool) -> Any:
    if not on:
        return None
    from tqdm import tqdm

    return tqdm(total=sum(_expected_runs(b) for b, _ in brackets), unit="run",
                desc=f"sweep {cfg.scenario.name} ({cfg.plant})")


def _tick(bar: Any, brackets: list[tuple[Bracket, Any]]) -> None:
    if bar is None:
        return
    bar.total = max(bar.n + 1, sum(_expected_runs(b) for b, _ in brackets))
    bar.update(1)


RunFunction = Callable[[RunSpec], dict[str, Any]]
