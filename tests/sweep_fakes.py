"""Synthetic run functions for tests/test_sweep.py: their answer is known without a co-simulation.

A separate, light module (no pytest, no hypothesis) because the engines' run processes import
it to unpickle the function they run.
"""

from __future__ import annotations

import math
import os
import signal
import time
from pathlib import Path

from cosim.sweep_run import RunSpec, run_one


def threshold_Ns(direction_deg: float) -> float:
    """The synthetic envelope: larger forward than backward [N s]."""
    return 6.0 + 4.0 * math.cos(math.radians(direction_deg))


def synthetic_run(spec: RunSpec) -> dict:
    """Recovered iff the impulse is at most :func:`threshold_Ns` of the direction."""
    return {"key": spec.key(), **spec.inputs(), "pid": os.getpid(),
            "recovered": spec.impulse_Ns <= threshold_Ns(spec.direction_deg)}


def segfault_once(marker_dir: str, spec: RunSpec) -> dict:
    """Killed by SIGSEGV the first time it runs ``spec``, as a DART crash would."""
    marker = Path(marker_dir) / spec.key().replace("|", "_")
    if not marker.exists():
        marker.write_text("crashed once")
        os.kill(os.getpid(), signal.SIGSEGV)
    return synthetic_run(spec)


def segfault_always(spec: RunSpec) -> dict:
    os.kill(os.getpid(), signal.SIGSEGV)
    return {}


def raise_error(spec: RunSpec) -> dict:
    raise RuntimeError("a bug in the run")


def slow_synthetic_run(pid_dir: str, spec: RunSpec) -> dict:
    """:func:`synthetic_run` taking 1 s, leaving its process id in ``pid_dir``."""
    (Path(pid_dir) / str(os.getpid())).write_text("")
    time.sleep(1.0)
    return synthetic_run(spec)


def kill_worker_once_then_run(marker_dir: str, key: str, spec: RunSpec) -> dict:
    """The real run function, except that the worker process running ``key`` dies the first time."""
    marker = Path(marker_dir) / "killed"
    if spec.key() == key and not marker.exists():
        marker.write_text(str(os.getpid()))
        os._exit(1)
    return run_one(spec)
