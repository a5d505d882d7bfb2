"""Behaviour identity across a refactor: record the built-in runs, then compare two recordings.

``python tools/compare_runs.py record DIR`` runs, with the checkout this script is in (``python -m`` from its root),
``ismpc-cosim run`` for ``push_recovery``, ``obstacle`` and ``mixed`` in both modes (DART plant,
no plots) and the LIP demo (``ismpc-lip-demo``), and keeps each run's ``log.csv`` and
``summary.json`` (the demo: its ``summary.json``) under ``DIR``, with the commit it ran.

``python tools/compare_runs.py compare BASE NEW`` says, run by run, whether the two recordings are
identical, except what measures the machine rather than the behaviour: the log's ``solve_time``
column and the summary's wall-clock fields (``mpc_ms``, ``fmu_step_ms``, ``plant_step_ms``,
``real_time_factor``, ``wall_s``, ``setup_s``) and the paths it wrote (the FMU, the demo's plot),
with the renamings listed in ``RENAMED_VALUES`` and ``ADDED_LOG_COLUMNS``. Exit 0 when all are identical,
1 otherwise (with the first differing values). A redesign that claims "behaviour unchanged" is
checked this way against the commit it started from.

``python tools/compare_runs.py record-lip DIR [--root TREE]`` runs, with the code of ``TREE``
(default this checkout; any tree that has ``cosim.lip_run.run_scenario_lip``, e.g. ``git
archive`` of the base commit), the three built-in scenarios on the ideal LIP with the step-timing
adaptation on, both modes, at the full pushes and at 0.8x (:data:`LIP_RUNS`), and keeps every
sample's outputs (``MPCOutput``'s references, DCM, predicted footsteps, margin, touch-down; the
discrete ones: phase, step, status, fallback, sub-region, adapted) as ``lip_timing.json``.
``compare`` then also reports, per run, "identical" (bit for bit), or the largest difference of a
real output [m, m/s, s] where the discrete ones are all the same, or the first discrete one
that differs (a different choice).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

#: (scenario, mode): the runs a refactor must leave unchanged
RUNS = [(sc, mode) for sc in ("push_recovery", "obstacle", "mixed") for mode in ("nonconvex", "standard")]
#: (scenario, mode, push scale) of the LIP runs with the step-timing adaptation on (record-lip)
LIP_RUNS = [(sc, mode, scale) for sc in ("push_recovery", "obstacle", "mixed") for mode in ("nonconvex", "standard")
            for scale in (1.0, 0.8)]
#: columns and fields that measure the machine (wall-clock), not the behaviour
LOG_TIMING_COLUMNS = {"solve_time"}
#: (and where its files were written: the FMU's path, the demo's plot path)
SUMMARY_TIMING_FIELDS = {"mpc_ms", "fmu_step_ms", "plant_step_ms", "real_time_factor", "wall_s", "setup_s", "fmu",
                         "plot"}


#: the checkout this script belongs to: its code is what ``record`` runs
ROOT = Path(__file__).resolve().parents[1]


#: what ``record`` runs in the recorded tree (python -c from its root, so that its packages are imported): the
#: CLI's own ``_run_one`` (the same log.csv and summary.json as ``ismpc-cosim run``), and beside them
#: ``exact.json``: every log column's float64 bytes (hex, in row order), the plant events and the footsteps with
#: every float as its repr (the shortest string that reads back to the same bits), so that ``compare`` proves
#: bit identity where log.csv's 9 significant digits cannot
_RECORD_SNIPPET = """
import json, sys
from pathlib import Path
import numpy as np
from cosim.cli import _run_one
from cosim.scenario import load_scenario
from dataclasses import asdict, is_dataclass
def exact(v):
    if is_dataclass(v):
        v = asdict(v)
    if isinstance(v, dict):
        return {str(k): exact(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [exact(x) for x in v]
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, np.ndarray):
        return exact(v.tolist())
    if isinstance(v, np.integer):
        return int(v)
    return v if isinstance(v, (int, str, bool, type(None))) else repr(v)
for sc, mode in json.loads(sys.argv[1]):
    d = Path(sys.argv[2]) / f"{sc}_{mode}"
    run = _run_one(load_scenario(sc), mode, d, None, False)["run"]
    cols = {k: np.asarray(v, dtype="<f8").tobytes().hex() for k, v in run.log.columns.items()}
    (d / "exact.json").write_text(json.dumps({"log": cols, "events": exact(run.events),
                                              "footsteps": exact(run.footsteps)}))
    print(f"recorded {d}", flush=True)
"""


def record(out: Path, root: Path = ROOT) -> None:
    out.mkdir(parents=True, exist_ok=True)
    out, root = out.resolve(), root.resolve()
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=root).stdout.strip()
    (out / "commit.txt").write_text(commit + "\n")
    # python -c / -m from the tree's root, so that its packages are imported (the console scripts put their own
    # folder first on sys.path and would import the editable install's checkout, whichever checkout this is);
    # TQDM_DISABLE: no progress bars
    env = {**os.environ, "TQDM_DISABLE": "1"}
    subprocess.run([sys.executable, "-c", _RECORD_SNIPPET, json.dumps(RUNS), str(out)], check=True, cwd=root, env=env)
    demo = out / "lip_demo"
    demo.mkdir(exist_ok=True)
    subprocess.run([sys.executable, "-m", "ismpc_core.demo", "--out", str(demo)], check=True,
                   stdout=subprocess.DEVNULL, cwd=root)
    print(f"recorded {demo}")


#: what record-lip runs in the recorded tree (python -c from its root, so that its packages are imported)
_LIP_SNIPPET = """
import json, sys
import numpy as np
from cosim.lip_run import run_scenario_lip
from cosim.scenario import load_scenario
REAL = ("com_pos_ref", "com_vel_ref", "com_acc_ref", "zmp_ref", "zmp_vel_ref", "lfoot_pos_ref", "lfoot_vel_ref",
        "rfoot_pos_ref", "rfoot_vel_ref", "dcm", "footsteps", "stance", "zmp_box_growth", "margin", "touchdown_time")
DISCRETE = ("support_foot", "phase", "step_index", "status", "fallback", "selected_index", "used_index",
            "feasible_count", "timing_adapted")
runs = {}
for sc, mode, scale in json.loads(sys.argv[1]):
    r = run_scenario_lip(load_scenario(sc).with_pushes_scaled(scale), mode, {"timing_adaptation": True})
    runs[f"{sc}_{mode}_x{scale}"] = [
        {"real": {k: np.asarray(getattr(o, k), dtype=float).ravel().tolist() for k in REAL},
         "discrete": {k: (v.item() if hasattr(v, "item") else v) for k in DISCRETE for v in [getattr(o, k)]}}
        for o in r.run.outputs]
import ismpc_core
print(f"(code of {ismpc_core.__file__})")
json.dump(runs, open(sys.argv[2], "w"))
"""


def record_lip(out: Path, root: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    out, root = out.resolve(), root.resolve()
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=root).stdout.strip()
    (out / "commit.txt").write_text((commit or f"(tree {root}, not a git checkout)") + "\n")
    subprocess.run([sys.executable, "-c", _LIP_SNIPPET, json.dumps(LIP_RUNS), str(out / "lip_timing.json")],
                   check=True, cwd=root)
    print(f"recorded {out / 'lip_timing.json'} ({len(LIP_RUNS)} LIP runs, timing adaptation on, code of {root})")


def compare_lip(base: Path, new: Path) -> int:
    """Run by run: identical, the largest real difference (same discrete outputs), or the first
    discrete difference. 0 when every run has the same discrete outputs (real ones may differ by
    rounding: the caller reads the largest difference)."""
    a, b = json.loads(base.read_text()), json.loads(new.read_text())
    bad = 0
    for name in sorted(a):
        if name not in b or len(a[name]) != len(b[name]):
            print(f"{name:34s} DIFFERENT: {'missing' if name not in b else 'another number of samples'}")
            bad += 1
            continue
        worst, where, first = 0.0, "", None
        for k, (x, y) in enumerate(zip(a[name], b[name])):
            if x["discrete"] != y["discrete"] and first is None:
                first = f"sample {k}: {x['discrete']} vs {y['discrete']}"
            for key, xs in x["real"].items():
                ys = y["real"][key]
                if len(xs) != len(ys):
                    first = first or f"sample {k}: {key} has {len(xs)} vs {len(ys)} entries"
                    continue
                for u, v in zip(xs, ys):
                    d = abs(u - v) if not (math.isnan(u) and math.isnan(v)) else 0.0
                    if d > worst or (math.isnan(d) and not math.isnan(worst)):
                        worst, where = d, f"{key} at sample {k}"
        if first is not None:
            bad += 1
            print(f"{name:34s} DIFFERENT choice: {first}")
        elif worst == 0.0:
            print(f"{name:34s} identical")
        else:
            print(f"{name:34s} same choices; largest real difference {worst:.3e} ({where})")
    return 1 if bad else 0


#: renamed values, base -> new, by the summary key they sit under (narrow: only this key, only this value):
#: the footstep's "qp" names FallbackQP's code 0 by the FMU's word "none" (it said "nominal" before)
RENAMED_VALUES = {"qp": {"nominal": "none"}}
#: log columns a newer recording may add: every FMU output is logged (before, the master's own
#: list of 49 left out the ZMP velocity reference)
ADDED_LOG_COLUMNS = {"zmp_ref_vx", "zmp_ref_vy"}


def _strip(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: RENAMED_VALUES[k].get(v, v) if k in RENAMED_VALUES and isinstance(v, str) else _strip(v)
                for k, v in value.items() if k not in SUMMARY_TIMING_FIELDS}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _first_difference(a: Any, b: Any, where: str = "") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return f"{where}: keys {sorted(a.keys() ^ b.keys())} in one only"
        for k in a:
            d = _first_difference(a[k], b[k], f"{where}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{where}: length {len(a)} vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = _first_difference(x, y, f"{where}[{i}]")
            if d:
                return d
        return None
    same = a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))
    return None if same else f"{where}: {a!r} vs {b!r}"


def _summary(path: Path) -> Any:
    return _strip(json.loads(path.read_text()))


def _log(path: Path) -> list[dict[str, str]]:
    with path.open() as f:
        return [{k: v for k, v in row.items() if k not in LOG_TIMING_COLUMNS | ADDED_LOG_COLUMNS}
                for row in csv.DictReader(f)]


def _exact_difference(base: Path, new: Path) -> str | None:
    """The first bit-level difference of two ``exact.json`` (log columns as float64 bytes, events, footsteps)."""
    a, b = json.loads(base.read_text()), json.loads(new.read_text())
    skip = LOG_TIMING_COLUMNS | ADDED_LOG_COLUMNS
    la = {k: v for k, v in a["log"].items() if k not in skip}
    lb = {k: v for k, v in b["log"].items() if k not in skip}
    if la.keys() != lb.keys():
        return f"exact.json: log columns {sorted(la.keys() ^ lb.keys())} in one only"
    for k in la:
        if la[k] != lb[k]:
            x, y = bytes.fromhex(la[k]), bytes.fromhex(lb[k])
            if len(x) != len(y):
                return f"exact.json: column {k} has {len(x) // 8} vs {len(y) // 8} rows"
            i = next(i for i in range(0, len(x), 8) if x[i : i + 8] != y[i : i + 8])
            u, v = struct.unpack("<d", x[i : i + 8])[0], struct.unpack("<d", y[i : i + 8])[0]
            return f"exact.json: column {k} row {i // 8}: {u!r} vs {v!r} (bits)"
    for key in ("events", "footsteps"):
        d = _first_difference(a[key], b[key], f"exact.json {key}")
        if d:
            return d
    return None


def compare(base: Path, new: Path) -> int:
    """Run by run: identical (bit for bit where both recordings have ``exact.json``) or the first difference."""
    bad = 0
    for d in sorted(p.name for p in base.iterdir() if p.is_dir()):
        diffs = []
        exact = (base / d / "exact.json").exists() and (new / d / "exact.json").exists()
        if exact:
            diff = _exact_difference(base / d / "exact.json", new / d / "exact.json")
            if diff:
                diffs.append(diff)
        for name, load in (("summary.json", _summary), ("log.csv", _log)):
            if not (base / d / name).exists():
                continue
            if not (new / d / name).exists():
                diffs.append(f"{name}: missing in {new / d}")
                continue
            diff = _first_difference(load(base / d / name), load(new / d / name), name)
            if diff:
                diffs.append(diff)
        bad += bool(diffs)
        same = "identical (bit for bit)" if exact else "identical"
        print(f"{d:26s} {same if not diffs else 'DIFFERENT: ' + '; '.join(diffs)}")
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record", help="the DART runs (RUNS) and the LIP demo")
    r.add_argument("out", type=Path)
    r.add_argument("--root", type=Path, default=ROOT, help="the tree whose code runs (default: this checkout)")
    c = sub.add_parser("compare")
    c.add_argument("base", type=Path)
    c.add_argument("new", type=Path)
    rl = sub.add_parser("record-lip", help="the LIP runs with the step-timing adaptation on (LIP_RUNS)")
    rl.add_argument("out", type=Path)
    rl.add_argument("--root", type=Path, default=ROOT, help="the tree whose code runs (default: this checkout)")
    args = ap.parse_args(argv)
    if args.cmd == "record":
        record(args.out, args.root)
        return 0
    if args.cmd == "record-lip":
        record_lip(args.out, args.root)
        return 0
    rc = 0
    if any(p.is_dir() for p in args.base.iterdir()):
        rc = compare(args.base, args.new)
    if (args.base / "lip_timing.json").exists():
        if (args.new / "lip_timing.json").exists():
            rc = max(rc, compare_lip(args.base / "lip_timing.json", args.new / "lip_timing.json"))
        else:
            print(f"lip_timing.json: missing in {args.new} (record-lip it)")
            rc = 1
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
