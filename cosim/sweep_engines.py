"""Where the runs of a sweep execute: a process per run on this machine, or a dask cluster.

Both engines take the same run function (:func:`cosim.sweep_run.run_one` by default) and give
the driver (:func:`cosim.sweep.sweep`) the same three calls: ``submit(spec) -> handle``,
``wait(handles, return_when)`` (as :func:`concurrent.futures.wait`) and ``result(handle) ->
record``. A run that dies is recorded, never raised: ``failed`` says why, ``attempts`` how many
times it was started.

- :class:`LocalEngine`: ``workers`` threads of a :class:`~concurrent.futures.ThreadPoolExecutor`
  each start one *process per run* (multiprocessing's forkserver, whose server has imported the
  co-simulation once, so a run starts in milliseconds with fresh dartpy / pythonfmu state) and
  wait for its record through a pipe. A process killed by a signal (negative exit code, e.g. a
  segfault in DART) is started once more, then recorded as failed. A crash therefore costs that
  run only, not a pool (a ProcessPoolExecutor whose worker dies breaks every pending future).
- :class:`DaskEngine`: a ``distributed.Client`` on an existing scheduler (``tcp://HOST:PORT``) or
  a given client (a LocalCluster in the tests). The run function executes in the worker process;
  a worker that dies mid-run is restarted by its nanny and the scheduler re-runs the task on a
  live worker, up to ``distributed.scheduler.allowed-failures`` times (dask's default: 3); the
  record's ``attempts`` is 1 + the number of workers that died running it (the scheduler's
  count), and a task that exhausts them is recorded as failed (KilledWorker).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import traceback
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor
from concurrent.futures import wait as futures_wait
from typing import Any, Callable, Iterable

from .sweep_run import RunSpec, run_one

#: modules the forkserver imports once, so that each run's process starts with them loaded
PRELOAD = ["cosim.sweep_run", "cosim.master", "cosim.summary", "cosim.lip_plant", "cosim.plant", "fmpy"]
#: a run started this many times and killed each time by a signal is recorded as failed
LOCAL_ATTEMPTS = 2


def failed_record(spec: RunSpec, reason: str, attempts: int) -> dict[str, Any]:
    """The record of a run that produced none (counted as not recovered by the bisection)."""
    return {"key": spec.key(), **spec.inputs(), "recovered": False, "failed": reason, "attempts": attempts}


def _child(run_fn: Callable[[RunSpec], dict[str, Any]], spec: RunSpec, conn: Any) -> None:
    # the parent stops the runs on Ctrl-C (terminate): a SIGINT from the terminal, which reaches
    # the whole process group, must not turn into a traceback here first
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        rec = run_fn(spec)
    except BaseException as e:  # an exception of the run is a result to record, not a crash
        conn.send(("error", f"{type(e).__name__}: {e}", traceback.format_exc(limit=8)))
        conn.close()
        os._exit(1)
    conn.send(("ok", rec, ""))
    conn.close()


class LocalEngine:
    """A process per run on this machine, at most ``workers`` at a time (default: the cores)."""

    name = "local"

    def __init__(self, workers: int | None = None, run_fn: Callable[[RunSpec], dict[str, Any]] = run_one) -> None:
        n = (os.cpu_count() or 1) if workers is None else workers
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"--workers: must be an integer >= 1, got {workers!r}")
        self.workers = n
        self._run_fn = run_fn
        self._ctx = multiprocessing.get_context("forkserver")
        self._ctx.set_forkserver_preload(PRELOAD)
        self._pool = ThreadPoolExecutor(max_workers=n, thread_name_prefix="sweep-run")
        self._procs: set[Any] = set()
        self._lock = threading.Lock()
        self._stopping = threading.Event()

    def submit(self, spec: RunSpec) -> Future:
        return self._pool.submit(self._isolated, spec)

    @staticmethod
    def wait(handles: Iterable[Future], return_when: str = FIRST_COMPLETED):
        return futures_wait(list(handles), return_when=return_when)

    @staticmethod
    def result(handle: Future) -> dict[str, Any]:
        return handle.result()

    def _isolated(self, spec: RunSpec) -> dict[str, Any]:
        reasons = []
        for attempt in range(1, LOCAL_ATTEMPTS + 1):
            kind, payload, rc = self._attempt(spec)
            if kind == "ok":
                payload["attempts"] = attempt
                if reasons:
                    payload["retried_after"] = reasons
                return payload
            if kind == "error":  # the run raised: deterministic, running it again gives the same
                return failed_record(spec, payload, attempt)
            reasons.append(payload)
            if rc is None or rc >= 0 or self._stopping.is_set():
                break  # only a death by a signal (negative exit code) is retried
        return failed_record(spec, "; ".join(reasons), attempt)

    def _attempt(self, spec: RunSpec) -> tuple[str, Any, int | None]:
        recv, send = self._ctx.Pipe(duplex=False)
        p = self._ctx.Process(target=_child, args=(self._run_fn, spec, send), daemon=True)
        with self._lock:
            if self._stopping.is_set():
                return "stopped", "the sweep was interrupted", None
            p.start()
            self._procs.add(p)
        send.close()  # only the child writes: recv() then sees EOF when it dies without a record
        try:
            msg = recv.recv()
        except EOFError:
            msg = None
        finally:
            recv.close()
        p.join()
        with self._lock:
            self._procs.discard(p)
        rc = p.exitcode
        if msg is not None and msg[0] == "ok":
            return "ok", msg[1], rc
        if msg is not None:
            return "error", msg[1], rc
        if rc is not None and rc < 0:
            try:
                sig = signal.Signals(-rc).name
            except ValueError:
                sig = f"signal {-rc}"
            return "crash", f"process killed by {sig} (exit code {rc})", rc
        return "crash", f"process exited with code {rc} without a result", rc

    def abort(self) -> None:
        """Stop: no new run starts, the running ones are terminated (their records are lost)."""
        self._stopping.set()
        with self._lock:
            procs = list(self._procs)
        for p in procs:
            if p.is_alive():
                p.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        self._pool.shutdown(wait=True)


class DaskEngine:
    """The runs as tasks on a dask.distributed cluster (``scheduler``: ``tcp://HOST:PORT`` or a
    ``distributed.Client``). The FMU path must be readable on the workers (a shared file system)
    and the workers need this package installed."""

    name = "dask"

    def __init__(self, scheduler: Any, run_fn: Callable[[RunSpec], dict[str, Any]] = run_one,
                 timeout_s: float = 30.0) -> None:
        try:
            from distributed import Client
        except ImportError as e:
            raise ModuleNotFoundError("dask.distributed is needed for --scheduler: pip install "
                                      "'nonconvex-ismpc[cluster]'", name="distributed") from e
        self._own = not isinstance(scheduler, Client)
        self._client = Client(scheduler, timeout=timeout_s) if self._own else scheduler
        info = self._client.scheduler_info(n_workers=-1)
        self.workers = sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values())
        self._run_fn = run_fn
        self._specs: dict[str, tuple[RunSpec, Any]] = {}

    def submit(self, spec: RunSpec) -> Any:
        fut = self._client.submit(self._run_fn, spec, pure=False)
        self._specs[fut.key] = (spec, fut)
        return fut

    @staticmethod
    def wait(handles: Iterable[Any], return_when: str = FIRST_COMPLETED):
        from distributed import wait

        return wait(list(handles), return_when=return_when)

    def result(self, handle: Any) -> dict[str, Any]:
        spec, _ = self._specs.pop(handle.key)
        deaths = self._worker_deaths(handle.key)
        try:
            rec = handle.result()
        except Exception as e:  # KilledWorker (too many deaths), or the run function raised
            rec = failed_record(spec, f"{type(e).__name__}: {e}", deaths + 1)
        else:
            rec["attempts"] = deaths + 1
        handle.release()
        return rec

    def _worker_deaths(self, key: str) -> int:
        """How many workers died while running task ``key`` (the scheduler's ``suspicious``)."""

        def suspicious(dask_scheduler: Any = None, key: str = "") -> int:  # runs on the scheduler
            ts = dask_scheduler.tasks.get(key)
            return 0 if ts is None else int(ts.suspicious)

        return int(self._client.run_on_scheduler(suspicious, key=key))

    def abort(self) -> None:
        """Cancel the tasks not yet finished."""
        self._client.cancel([f for _, f in self._specs.values()])
        self._specs.clear()

    def close(self) -> None:
        if self._own:
            self._client.close()
