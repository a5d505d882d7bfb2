"""What recording the replay costs the loop: `ismpc-cosim run SCENARIO --no-plots` with and without
`--viewer html`, interleaved (ABBA order, so a drift of the machine's load hits both alike).

    python benchmarks/bench_viewer.py [--scenario obstacle] [--pairs 6]

Per run it reads ``wall_s`` from summary.json (the stepping loop, where the pose recorder works)
and the process's own wall time (which also has the FMU load, the summary and, with the viewer,
writing robot.html). Prints every run and the medians; the loop's slowdown is
median(wall_s with) / median(wall_s without) - 1, and the median of the pairs' ratios (the two
runs of a pair are back to back, so they see about the same load). On a loaded machine both swing
by tens of percent; ``--inprocess N`` also runs the scenario N times in this process with the
recorder wrapped in a stopwatch: the time spent inside the recorder over the loop's wall time is
its share of the loop, which the load inflates alike on both sides.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def one_run(scenario: str, viewer: bool, out: Path) -> tuple[float, float]:
    cmd = [sys.executable, "-m", "cosim.cli", "run", scenario, "--no-plots", "--out", str(out)]
    if viewer:
        cmd += ["--viewer", "html"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr[-2000:]}")
    if viewer and not (out / "robot.html").is_file():
        raise SystemExit(f"{out}/robot.html was not written")
    return json.loads((out / "summary.json").read_text())["wall_s"], wall


class TimedObserver:
    """Wraps an observer and adds up the wall time spent in its step_finished [s]."""

    def __init__(self, inner) -> None:
        self.inner, self.seconds, self.calls = inner, 0.0, 0

    def step_finished(self, t, plant, measurement, outputs) -> None:
        t0 = time.perf_counter()
        self.inner.step_finished(t, plant, measurement, outputs)
        self.seconds += time.perf_counter() - t0
        self.calls += 1


def inprocess(scenario: str, runs: int) -> None:
    sys.path.insert(0, str(ROOT))
    from cosim.master import run_cosim
    from cosim.pose_log import PoseRecorder
    from cosim.scenario import load_scenario

    shares = []
    for i in range(runs):
        obs = TimedObserver(PoseRecorder())
        run = run_cosim(load_scenario(scenario), observers=(obs,))
        shares.append(obs.seconds / run.wall_s)
        print(f"in-process run {i}: loop {run.wall_s:.2f} s, in the recorder {obs.seconds * 1e3:.1f} ms over "
              f"{obs.calls} steps ({len(obs.inner)} frames): {100 * shares[-1]:.2f} % of the loop", flush=True)
    print(f"median share of the loop spent recording: {100 * statistics.median(shares):.2f} %")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="obstacle")
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--inprocess", type=int, default=0, metavar="N",
                    help="also N in-process runs measuring the time inside the recorder")
    args = ap.parse_args(argv)
    if args.inprocess:
        inprocess(args.scenario, args.inprocess)
    res: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
    with tempfile.TemporaryDirectory(prefix="bench_viewer_") as tmp:
        one_run(args.scenario, False, Path(tmp) / "warmup")  # builds the FMU if it is stale
        for i in range(args.pairs):
            for viewer in ((False, True) if i % 2 == 0 else (True, False)):
                loop, wall = one_run(args.scenario, viewer, Path(tmp) / f"{i}_{int(viewer)}")
                res[viewer].append((loop, wall))
                print(f"pair {i} viewer={'html' if viewer else 'off '}: loop {loop:6.2f} s, process {wall:6.2f} s",
                      flush=True)
    med = {v: (statistics.median(x[0] for x in r), statistics.median(x[1] for x in r)) for v, r in res.items()}
    print(f"median loop wall_s: without {med[False][0]:.2f} s, with --viewer html {med[True][0]:.2f} s "
          f"({100 * (med[True][0] / med[False][0] - 1):+.1f} %)")
    print(f"median process wall: without {med[False][1]:.2f} s, with --viewer html {med[True][1]:.2f} s "
          f"({100 * (med[True][1] / med[False][1] - 1):+.1f} %)")
    ratios = [w[0] / o[0] for o, w in zip(res[False], res[True])]
    print(f"median of the pairs' loop ratios (with / without): {statistics.median(ratios):.3f} "
          f"(range {min(ratios):.3f} - {max(ratios):.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
