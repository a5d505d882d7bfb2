"""Per-iteration time of the full MPC step (both axes, assembly + selection + solve).

Runs a 12-step walk on an ideal LIP (standard and non-convex modes, plus the
non-convex mode with an obstacle on the path) and prints JSON with the median
and p99 of ``MPCOutput.solve_time_s`` [ms]. Also reports the cost of the
non-convex additions (decomposition + feasibility check + selection) as a ratio
to the standard iteration, the cost of brute-force enumeration (one QP per
sub-region) for comparison, and the step-timing adaptation's cost: with it on
where it is never needed (a nominal walk, interleaved with it off), and the
search itself at the samples of the paper's full push where it runs (in single
support, and in the double supports after it), against the median non-convex
iteration and against the iterations that need a fallback QP. ``--dart-swing``: the iteration
with the swing the DART master drives (the bounded crossing swing of issue #17), push_recovery
at 0.87x and 1.0x on the ideal LIP: median / p90 / max.

    .venv/bin/python benchmarks/bench_mpc.py [--repeat 3] [--only-timing | --dart-swing]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ismpc_core import ISMPC, FootstepPlan, ISMPCParams, Obstacle  # noqa: E402
from ismpc_core.lip_sim import Kick, simulate_lip  # noqa: E402


def _walk_times(mode, obstacles=(), repeat=3):
    p = ISMPCParams()
    plan = FootstepPlan.from_walk(p, stride_x=0.2, n_steps=12, first_swing="left")
    times = []
    for _ in range(repeat):
        mpc = ISMPC(p, plan, mode=mode)
        run = simulate_lip(mpc, plan.end_time, obstacles=obstacles)
        times += [o.solve_time_s for o in run.outputs]
    t = 1e3 * np.array(times)
    return {"median_ms": round(float(np.median(t)), 4), "p99_ms": round(float(np.percentile(t, 99)), 4),
            "samples": len(t)}


def _selection_overhead(obstacles, repeat=3):
    """Non-convex additions (decomposition + F^k per sub-region + selection), timed inside the real
    iterations of a non-convex walk, against the standard iterations of the same walk run side by
    side; and brute-force enumeration (one QP per sub-region) at the same instants."""
    p = ISMPCParams()
    plan = FootstepPlan.from_walk(p, stride_x=0.2, n_steps=12, first_swing="left")
    t_std, t_add, t_brute, n_regions = [], [], [], []
    for _ in range(repeat):
        std = ISMPC(p, plan, mode="standard")
        ncv = ISMPC(p, plan, mode="nonconvex")
        probe = ISMPC(p, plan, mode="nonconvex")

        runs = []
        for mpc in (std, ncv):
            runs.append(simulate_lip(mpc, plan.end_time, obstacles=obstacles if mpc is ncv else ()))
        t_std += [o.solve_time_s for o in runs[0].outputs if len(o.footsteps)]
        t_add += [o.selection_time_s for o in runs[1].outputs if len(o.footsteps)]
        # brute force at the states of the non-convex run
        for k, (o, c) in enumerate(zip(runs[1].outputs, runs[1].com)):
            if not len(o.footsteps) or k % 5:
                continue
            probe.state.k = k
            prev = runs[1].outputs[k - 1] if k else o
            it = probe.prepare([*prev.com_pos_ref[:2], p.com_height], [*prev.com_vel_ref[:2], 0.0],
                               prev.zmp_ref, obstacles)
            t0 = time.perf_counter()
            for i in range(len(it.regions)):
                probe.solve(it, i)
            t_brute.append(time.perf_counter() - t0)
            n_regions.append(len(it.regions))
    med = lambda a: float(np.median(a))  # noqa: E731
    return {
        "standard_iteration_ms": round(1e3 * med(t_std), 4),
        "nonconvex_additions_ms": round(1e3 * med(t_add), 4),
        "additions_over_standard": round(med(t_add) / med(t_std), 4),
        "brute_force_ms": round(1e3 * med(t_brute), 4),
        "brute_force_over_additions": round(med(t_brute) / med(t_add), 1),
        "median_subregions": med(n_regions),
    }


def _paired_not_needed(p, plan, repeat):
    """The adaptation on but never needed (a nominal walk), paired: a controller with it off and
    one with it on take every sample's same measurement one right after the other (in turns,
    which goes first), so that both iterations of a pair see the same load. Returns the median of
    the on / off ratio of the pairs' iteration times (``MPCOutput.solve_time_s``) minus 1, and both
    medians [s]; the outputs are checked equal (the search never runs)."""
    ratios, t_off, t_on = [], [], []
    for _ in range(repeat):
        off = ISMPC(p, plan, mode="nonconvex")
        on = ISMPC(p.replace(timing_adaptation=True), plan, mode="nonconvex")
        step_off, turn = off.step, [0]

        def both(*args, **kwargs):
            turn[0] += 1
            if turn[0] % 2:
                a = step_off(*args, **kwargs)
                b = on.step(*args, **kwargs)
            else:
                b = on.step(*args, **kwargs)
                a = step_off(*args, **kwargs)
            if not np.array_equal(a.zmp_ref, b.zmp_ref):
                raise AssertionError("timing adaptation on changed a nominal walk's output")
            if len(a.footsteps):
                ratios.append(b.solve_time_s / a.solve_time_s)
                t_off.append(a.solve_time_s)
                t_on.append(b.solve_time_s)
            return a

        off.step = both  # (simulate_lip steps `off`; `on` follows it sample by sample)
        simulate_lip(off, plan.end_time)
    return float(np.median(ratios)) - 1.0, float(np.median(t_off)), float(np.median(t_on))


def _paired_search(p, plan, kicks, repeat):
    """The search against a nominal iteration run right after it: a controller replays the
    nominal walk's measurements (recorded once; the walk is deterministic) sample by sample next
    to the pushed controller with the adaptation on, and each search (timed inside the pushed
    iteration) is divided by the replaying controller's iteration of the same sample
    (``MPCOutput.solve_time_s``), which ran a moment before or after it (in turns) under the same
    load. Returns the ratios (one per search) and those nominal iterations [s]."""
    from ismpc_core import controller as ctl

    inputs = []
    nominal = ISMPC(p, plan, mode="nonconvex")
    nominal_step = nominal.step

    def record(*args, **kwargs):
        inputs.append((args, kwargs))
        return nominal_step(*args, **kwargs)

    nominal.step = record
    simulate_lip(nominal, plan.end_time)
    ratios, searched, replayed = [], [], []
    original = ctl.ISMPC._timing_search

    def timed(self, it, obstacles):
        t0 = time.perf_counter()
        d = original(self, it, obstacles)
        searched.append(time.perf_counter() - t0)
        return d

    for _ in range(repeat):
        replay = ISMPC(p, plan, mode="nonconvex")
        pushed = ISMPC(p.replace(timing_adaptation=True), plan, mode="nonconvex")
        pushed_step = pushed.step

        def both(*args, **kwargs):
            n, k = len(searched), pushed.state.k
            a, kw = inputs[k]
            if k % 2:  # in turns, which goes first (an iteration after the other one's is colder)
                ref = replay.step(*a, **kw)
                out = pushed_step(*args, **kwargs)
            else:
                out = pushed_step(*args, **kwargs)
                ref = replay.step(*a, **kw)
            if len(searched) > n and len(ref.footsteps):
                ratios.append(searched[-1] / ref.solve_time_s)
                replayed.append(ref.solve_time_s)
            return out

        pushed.step = both
        ctl.ISMPC._timing_search = timed
        try:
            simulate_lip(pushed, plan.end_time, kicks)
        finally:
            ctl.ISMPC._timing_search = original
    return ratios, replayed


def _timing_cost(repeat=3):
    """The step-timing adaptation: (a) on but never needed, a nominal non-convex walk against the
    same walk with it off (interleaved runs, median iteration); (b) the search (timing problem +
    rule) at the samples of the paper's full push where it runs, against (a)'s median iteration
    and against the iterations of the same push without it that need a fallback QP (the cost the
    search adds to the iteration it runs in). Wall clock, and the CPU time of the nominal
    iteration and of the search (``time.thread_time``: what a shared machine's load inflates less)."""
    from ismpc_core import controller as ctl

    from cosim.lip_run import HRP4_COM_HEIGHT, HRP4_LEFT_FOOT, HRP4_MASS, HRP4_RIGHT_FOOT

    p = ISMPCParams(com_height=HRP4_COM_HEIGHT)
    plan = FootstepPlan.from_walk(p, 0.2, 0.0, 10, "left", HRP4_LEFT_FOOT, HRP4_RIGHT_FOOT)
    on, off, off_cpu = [], [], []
    step = ctl.ISMPC.step

    def cpu_timed_step(self, *args, **kwargs):  # the iteration's CPU time (the machine may be shared)
        c0 = time.thread_time()
        out = step(self, *args, **kwargs)
        if len(out.footsteps):
            off_cpu.append(time.thread_time() - c0)
        return out

    search, search_cpu, found, phase, search_k = [], [], [], [], []
    original = ctl.ISMPC._timing_search

    def timed(self, it, obstacles):
        t0, c0 = time.perf_counter(), time.thread_time()
        d = original(self, it, obstacles)
        search.append(time.perf_counter() - t0)
        search_cpu.append(time.thread_time() - c0)
        found.append(d is not None)
        phase.append(it.phase)
        search_k.append(self.state.k)
        return d

    dv = (100.0 * p.sampling_time / HRP4_MASS, 135.0 * p.sampling_time / HRP4_MASS)  # the paper's push
    kicks = [Kick(4.0 + i * p.sampling_time, dv) for i in range(10)]
    fallback = []  # the same push without the adaptation: the iterations that need a fallback QP
    own = []  # search / the iteration it runs in (which includes it), per search
    per_repeat = []  # median search / median nominal iteration of each repeat (the load drifts)
    # one repeat: the nominal walk off and on, then the push without and with the adaptation, so
    # that each repeat's ratio compares what ran close in time on a shared machine
    for _ in range(repeat):
        n_off, n_search = len(off), len(search)
        for flag, acc in ((False, off), (True, on)):
            ctl.ISMPC.step = cpu_timed_step if not flag else step
            try:
                run = simulate_lip(ISMPC(p.replace(timing_adaptation=flag), plan, mode="nonconvex"), plan.end_time)
            finally:
                ctl.ISMPC.step = step
            acc += [o.solve_time_s for o in run.outputs if len(o.footsteps)]
        run = simulate_lip(ISMPC(p, plan, mode="nonconvex"), plan.end_time, kicks)
        fallback += [o.solve_time_s for o in run.outputs if o.status != "optimal"]
        ctl.ISMPC._timing_search = timed
        try:
            run = simulate_lip(ISMPC(p.replace(timing_adaptation=True), plan, mode="nonconvex"), plan.end_time, kicks)
        finally:
            ctl.ISMPC._timing_search = original
        assert all(abs(run.outputs[k].time - k * p.sampling_time) < 1e-9 for k in search_k[n_search:])
        own += [t / run.outputs[k].solve_time_s for t, k in zip(search[n_search:], search_k[n_search:])]
        per_repeat.append(float(np.median(search[n_search:]) / np.median(off[n_off:])))
    paired = _paired_not_needed(p, plan, repeat)
    paired_search, replayed = _paired_search(p, plan, kicks, repeat)
    med = lambda a: float(np.median(a))  # noqa: E731
    # the searches in single support (the push's own step) and in double support (the next ones)
    ss = [t for t, ph in zip(search, phase) if ph == "single"]
    ds = [t for t, ph in zip(search, phase) if ph == "double"]
    return {
        "iteration_off_ms": round(1e3 * med(off), 4),
        "iteration_on_not_needed_ms": round(1e3 * med(on), 4),
        "not_needed_over_off": round(med(on) / med(off) - 1.0, 4),
        "not_needed_over_off_paired": round(paired[0], 4),
        "paired_iteration_off_ms": round(1e3 * paired[1], 4),
        "paired_iteration_on_ms": round(1e3 * paired[2], 4),
        "searches": len(search),
        "searches_that_found_a_timing": int(sum(found)),
        "search_median_ms": round(1e3 * med(search), 4),
        "search_p90_ms": round(1e3 * float(np.percentile(search, 90)), 4),
        "search_over_iteration": round(med(search) / med(off), 4),
        "search_over_iteration_per_repeat": [round(r, 4) for r in per_repeat],
        "search_share_of_its_iteration": round(med(own), 4),
        "search_over_nominal_paired": round(med(paired_search), 4),
        "paired_nominal_iteration_ms": round(1e3 * med(replayed), 4),
        "search_over_nominal_paired_p25_p75": [round(float(np.percentile(paired_search, q)), 4) for q in (25, 75)],
        "iteration_off_cpu_ms": round(1e3 * med(off_cpu), 4),
        "search_cpu_median_ms": round(1e3 * med(search_cpu), 4),
        "search_over_iteration_cpu": round(med(search_cpu) / med(off_cpu), 4),
        "fallback_iteration_ms": round(1e3 * med(fallback), 4),
        "search_over_fallback_iteration": round(med(search) / med(fallback), 4),
        "search_mean_ms": round(1e3 * float(np.mean(search)), 4),
        "found_search_median_ms": round(1e3 * med([t for t, f in zip(search, found) if f]), 4) if any(found) else None,
        "single_support_searches": len(ss),
        "single_support_search_median_ms": round(1e3 * med(ss), 4) if ss else None,
        "double_support_searches": len(ds),
        "double_support_search_median_ms": round(1e3 * med(ds), 4) if ds else None,
    }


def _dart_swing_times(scales=(0.87, 1.0), repeat=3):
    """The iteration with the swing the DART master drives (issue #17: the tangent crossing route,
    the bounded-acceleration swing at ``DART_SWING_MAX_ACCEL``) on the ideal LIP, push_recovery at
    the pushes ``scales``, non-convex: median, p90 and max of ``solve_time_s`` [ms] over all
    samples, the single-support median, and the CPU time per iteration (``time.thread_time``,
    what a shared machine's load inflates less), its median and max."""
    from ismpc_core import controller as ctl

    from cosim.lip_run import run_scenario_lip
    from cosim.master import DART_CROSSING_SWING, DART_SWING_MAX_ACCEL
    from cosim.scenario import load_scenario

    params = {"swing_max_accel": DART_SWING_MAX_ACCEL, "crossing_swing": DART_CROSSING_SWING}
    step, cpu = ctl.ISMPC.step, []

    def cpu_timed_step(self, *args, **kwargs):
        c0 = time.thread_time()
        out = step(self, *args, **kwargs)
        cpu.append(time.thread_time() - c0)
        return out

    out = {}
    ctl.ISMPC.step = cpu_timed_step
    try:
        for scale in scales:
            wall, single = [], []
            cpu.clear()
            for _ in range(repeat):
                r = run_scenario_lip(load_scenario("push_recovery").with_pushes_scaled(scale), "nonconvex", params)
                wall += [o.solve_time_s for o in r.run.outputs]
                single += [o.solve_time_s for o in r.run.outputs if o.phase == "single"]
            t, c = 1e3 * np.array(wall), 1e3 * np.array(cpu)
            out[f"push_{scale}"] = {
                "median_ms": round(float(np.median(t)), 4), "p90_ms": round(float(np.percentile(t, 90)), 4),
                "max_ms": round(float(t.max()), 4), "single_support_median_ms": round(1e3 * float(np.median(single)), 4),
                "cpu_median_ms": round(float(np.median(c)), 4), "cpu_max_ms": round(float(c.max()), 4),
                "samples": len(t)}
    finally:
        ctl.ISMPC.step = step
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only-timing", action="store_true",
                    help="only the step-timing adaptation's entry (for interleaved runs of two trees)")
    ap.add_argument("--dart-swing", action="store_true",
                    help="only the iteration with the DART master's bounded crossing swing, push_recovery at 0.87x "
                         "and 1.0x on the ideal LIP (for interleaved runs of two trees)")
    a = ap.parse_args()
    if a.only_timing:
        print(json.dumps({"timing_adaptation": _timing_cost(a.repeat)}, indent=2))
        return
    if a.dart_swing:
        print(json.dumps({"dart_swing": _dart_swing_times(repeat=a.repeat)}, indent=2))
        return
    p = ISMPCParams()
    plan = FootstepPlan.from_walk(p, stride_x=0.2, n_steps=12, first_swing="left")
    obstacle = [Obstacle(center=plan.steps[3].target, size=(0.04, 0.07))]
    out = {
        "standard": _walk_times("standard", repeat=a.repeat),
        "nonconvex": _walk_times("nonconvex", repeat=a.repeat),
        "nonconvex_obstacle": _walk_times("nonconvex", obstacle, repeat=a.repeat),
        "selection_cost_no_obstacle": _selection_overhead((), a.repeat),
        "selection_cost_obstacle": _selection_overhead(obstacle, a.repeat),
        "timing_adaptation": _timing_cost(a.repeat),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
