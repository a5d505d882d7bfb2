"""One run of a robustness sweep: the scenario with its push turned and resized, co-simulated.

This is the function every engine executes (:mod:`cosim.sweep_engines`): a local process per
run or a dask worker. It takes a :class:`RunSpec` (picklable, plain data) and returns a JSON-able
record: the run's inputs and its summary's key fields, with ``recovered``.

The push (the scenario's first ``[[push]]``): its instant, duration and body are kept; its force
becomes horizontal, at ``direction_deg`` in the world xy-plane (0 = +x, forward; 90 = +y, left),
of magnitude ``impulse_Ns / duration``. The scenario's other pushes are left out (the envelope is
that of one push).

Recovered (``criterion``):

- ``dart``: the run completed without a fall (DART HRP-4 plant);
- ``lip``: the same FMU and master against :class:`cosim.lip_plant.LIPPlant`; recovered when,
  from the push instant on, every QP was optimal (no fallback sample): the paper's feasibility.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from fmu_src.nonconvex_ismpc_fmu_ports import QPStatus

from .scenario import Push, Scenario

PLANTS = ("lip", "dart")
CRITERIA = {
    "dart": "dart: the run completed without a fall (DART HRP-4, the scenario's whole duration)",
    "lip": "lip: from the push instant on, every QP of the gait generator was optimal (no fallback sample), "
           "ideal LIP plant through the same FMU and master",
}  # fmt: skip


@dataclass(frozen=True)
class RunSpec:
    """Inputs of one sweep run (SI units, degrees for the direction)."""

    scenario: Scenario  # the base scenario (its first push is the one swept)
    plant: str  # "lip" or "dart"
    mode: str  # "standard" or "nonconvex"
    timing: bool  # step-timing adaptation on
    direction_deg: float  # angle of the push force in the world xy-plane [deg]
    impulse_Ns: float  # |force| * duration [N s]
    fmu_path: str  # the FMU, built once by the parent

    @property
    def variant(self) -> str:
        return self.mode + ("+timing" if self.timing else "")

    def push(self) -> Push:
        p = self.scenario.pushes[0]
        f = self.impulse_Ns / p.duration
        a = math.radians(self.direction_deg)
        return Push(p.time, (f * math.cos(a), f * math.sin(a), 0.0), p.duration, p.body)

    def run_scenario(self) -> Scenario:
        """The scenario this run co-simulates: the swept push only, the variant's settings."""
        pushes = (self.push(),) if self.impulse_Ns > 0.0 else ()
        sc = Scenario(**{**self.scenario.__dict__, "pushes": pushes})
        return sc.with_mode(self.mode).with_settings({"timing_adaptation": self.timing})

    def key(self) -> str:
        """Identifies the run within a sweep directory (what ``--resume`` matches)."""
        return run_key(self.variant, self.direction_deg, self.impulse_Ns)

    def inputs(self) -> dict[str, Any]:
        p = self.push()
        return {"scenario": self.scenario.name, "plant": self.plant, "variant": self.variant,
                "direction_deg": self.direction_deg, "impulse_Ns": self.impulse_Ns,
                "push": {"time": p.time, "force": list(p.force), "duration": p.duration, "body": p.body},
                "fmu": self.fmu_path}  # fmt: skip


def run_key(variant: str, direction_deg: float, impulse_Ns: float) -> str:
    # rounded so that a float written to JSON and read back gives the same key
    return f"{variant}|{direction_deg:.6f}|{impulse_Ns:.9f}"


class FallbackAfter:
    """Loop observer that ends a LIP run at its first sample starting at ``push_time_s`` or later
    whose QP was not optimal: the LIP criterion (every QP optimal from the push on) is then
    decided, and the rest of the run would only cost time (a diverging LIP runs on until its CoM
    passes the fall speed). ``sampling_time_s``: the loop's step [s] (``t`` is a sample's end)."""

    def __init__(self, push_time_s: float, sampling_time_s: float) -> None:
        self.push_time_s, self.sampling_time_s = push_time_s, sampling_time_s

    def step_finished(self, t: float, plant: Any, measurement: Any, outputs: dict[str, float]) -> bool:
        started = t - self.sampling_time_s
        return started >= self.push_time_s - 1e-9 and int(outputs["qp_status"]) != QPStatus.optimal


def run_one(spec: RunSpec) -> dict[str, Any]:
    """Co-simulate ``spec`` and return its record (inputs, summary fields, ``recovered``).

    A run the master stops with a :class:`~cosim.master.CosimError` (references beyond the
    plant's sanity limits) is recorded as not recovered, with the message in ``error``; other
    exceptions are the engines' to report.
    """
    from .master import CosimError, run_cosim
    from .summary import summarize

    if spec.plant not in PLANTS:
        raise ValueError(f"plant: must be one of {PLANTS}, got {spec.plant!r}")
    wall0, cpu0 = time.perf_counter(), time.process_time()
    rec: dict[str, Any] = {"key": spec.key(), **spec.inputs(), "pid": os.getpid()}
    factory = None
    if spec.plant == "lip":
        from .lip_plant import LIPPlant

        factory = LIPPlant
    push_t = spec.scenario.pushes[0].time
    # on the LIP the first fallback sample after the push decides "not recovered": stop there
    run_scenario = spec.run_scenario()
    observers = (FallbackAfter(push_t, run_scenario.ismpc_params().sampling_time),) if spec.plant == "lip" else ()
    try:
        # a fall ends the run at once: the sweep needs whether, not how
        run = run_cosim(run_scenario, fmu_path=spec.fmu_path, plant_factory=factory, stop_on_fall=True,
                        fall_grace_s=0.0, observers=observers)
    except CosimError as e:
        rec.update(recovered=False, error=f"run stopped: {e}", wall_s=time.perf_counter() - wall0,
                   cpu_s=time.process_time() - cpu0)
        return rec
    s = summarize(run)
    t = run.log.array("t")
    status = run.log.array("qp_status")
    after = status[t >= push_t - 1e-9]
    bad_after = int(np.count_nonzero(after != 0))
    recovered = bool(run.completed) if spec.plant == "dart" else (bad_after == 0 and len(t) > 0)
    rec.update(
        recovered=recovered, completed=s["completed"], fell=s["fell"], fall_time=s["fall_time"],
        qp_infeasible_count=s["qp_infeasible_count"], qp_infeasible_after_push=bad_after,
        first_infeasible_time=s["first_infeasible_time"], steps_taken=s["steps_taken"],
        crossing_steps=s["crossing_steps"], timing_adaptations=s["timing_adaptations"]["count"],
        simulated_s=s["simulated_s"], wall_s=time.perf_counter() - wall0,
        cpu_s=time.process_time() - cpu0,  # this process's CPU time: what the run costs on an idle core
    )  # fmt: skip
    return rec
