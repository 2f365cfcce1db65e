"""Dask distributed as the engine of the studies (and of `codesign compare --jobs`).

An embedded `LocalCluster` (worker processes, one thread each, BLAS and OpenMP on one thread)
by default; an existing cluster by its scheduler address (`dask scheduler` and `dask worker`
on other machines, docs/studies.md). Tasks are submitted at once; a task warm-started from
another depends on its future, so Dask runs it after that one, on the same worker when it can
(where that worker's NLP set-up already is). A worker that dies loses nothing written: the
scheduler runs its tasks again elsewhere, and results are written by this process as they come.
"""

from __future__ import annotations

import logging
import os
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError

#: the environment of every worker process: numpy's BLAS and IPOPT's OpenMP on one thread
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: the environment Dask's nannies set in a worker process before it starts
PRE_SPAWN = "distributed.nanny.pre-spawn-environ"


def worker_environ() -> dict:
    """Dask's pre-spawn environment of its workers without MALLOC_TRIM_THRESHOLD_=65536, which
    hands freed memory back to the system at once: IPOPT's many small allocations then made a
    solve of short.yaml 24 % slower (0.36 s against 0.44 s, measured in one process with and
    without it); a study's points are short-lived, so glibc's own threshold is kept."""
    import dask

    env = dict(dask.config.get(PRE_SPAWN, default={}) or {})
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    return env


#: Dask settings of an embedded cluster, whose diagnostics nothing reads (no dashboard): the
#: event loops' health check every 500 ms (was 20), no statistical profiler in the workers, the
#: system monitor every 2 s (was 0.5). The scheduler, nannies and client share this process and
#: the workers' two cores: its CPU during a 16-point sweep of short.yaml went from about 0.26 to
#: 0.17 s (the tick alone to 0.19 s), the sweep's wall time about 4 % less (benchmarks/studies.py)
LOCAL_CONFIG = {
    "distributed.admin.tick.interval": "500ms",
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "2s",
}
#: seconds to reach a scheduler given by address, and to wait for its first worker
CONNECT_TIMEOUT_S = 10.0


@dataclass
class Task:
    """One call of the engine's function: `payload` (plain data), after the task `after`
    (whose result is passed as the second argument; None: no predecessor)."""

    index: int
    payload: dict[str, Any]
    after: int | None = None


@dataclass
class Failure:
    """A task the engine could not run (its workers died too often, or it was cancelled)."""

    index: int
    error: str
    extra: dict[str, Any] = field(default_factory=dict)


def default_workers() -> int:
    """The CPU count, at most 4 (as `codesign compare` has always used)."""
    return max(1, min(4, os.cpu_count() or 1))


def warm_up(models: Sequence[str | None] = ()) -> int:
    """Import what a point needs (CasADi, the loader, the strategies, the model components
    `models`) once per worker, so the first point's time is its own; returns the worker's
    process id. Only the study's own component: importing every built-in one took 0.8 s."""
    from ..models import registry
    from ..strategies import STRATEGIES  # noqa: F401
    from . import worker  # noqa: F401

    for name in models:
        if name:
            try:
                registry.get(name)
            except Exception:  # not found, or broken: the point that needs it says so
                pass
    return os.getpid()


def _worker_setup(models: Sequence[str | None]) -> None:
    """In every worker process, also one restarted after a death: Ctrl-C is for the client
    (a terminal sends it to the whole process group; the client cancels the points and closes
    the cluster, where the workers would otherwise die with a traceback each); then warm up."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm_up(models)


def _register_setup(client: Any, models: Sequence[str | None]) -> None:
    from distributed.diagnostics.plugin import WorkerPlugin

    names = [m for m in models if m]

    class StudyWorker(WorkerPlugin):
        name = "codesign-study-worker"

        def setup(self, worker: Any) -> None:
            _worker_setup(names)

    client.register_plugin(StudyWorker())


def _one_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return (text[0] if text else type(e).__name__)[:300]


class Engine:
    """A Dask client with its cluster (owned when embedded)."""

    def __init__(self, client: Any, cluster: Any | None, scheduler: str) -> None:
        self.client, self.cluster, self.scheduler = client, cluster, scheduler

    @classmethod
    def start(
        cls,
        workers: int | None = None,
        scheduler: str | None = None,
        models: Sequence[str | None] = (),
    ) -> Engine:
        """A LocalCluster of `workers` processes, or a client of the scheduler at `scheduler`;
        each worker imports the model components `models` as it starts.

        Raises InputError (one line) for a worker count below 1, a scheduler that cannot be
        reached, or one without workers.
        """
        import dask
        from distributed import Client, LocalCluster

        if workers is not None and workers < 1:
            raise InputError(f"{workers}: expected a number of workers >= 1", location="--workers")
        if scheduler is None:
            with dask.config.set({PRE_SPAWN: worker_environ(), **LOCAL_CONFIG}):
                cluster = LocalCluster(
                    n_workers=workers or default_workers(),
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    # its HTTP endpoints (health, and the dashboard if bokeh is installed) on a
                    # free port of the loopback: several studies at once, nothing on the network
                    dashboard_address="127.0.0.1:0",
                    silence_logs=logging.ERROR,
                    env=dict(THREAD_ENV),
                )
                engine = cls(Client(cluster), cluster, "local")
            _register_setup(engine.client, models)
            return engine
        where = f"--scheduler {scheduler}"
        if workers is not None:
            raise InputError(
                "give --workers or --scheduler, not both (the cluster has its own workers)",
                location=where,
            )
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError, TypeError) as e:
            raise InputError(
                f"cannot reach the scheduler: {_one_line(e)}", location=where
            ) from None
        try:
            client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as e:
            client.close()
            raise InputError(
                f"the scheduler has no workers ({_one_line(e)}); start some with "
                f"`dask worker {scheduler} --nthreads 1`",
                location=where,
            ) from None
        engine = cls(client, None, scheduler)
        _register_setup(client, models)
        return engine

    @property
    def workers(self) -> int:
        return len(self.client.scheduler_info().get("workers", {}))

    def describe(self) -> dict[str, Any]:
        """What results files record: the scheduler (`local`: an embedded LocalCluster) and
        the worker count."""
        return {"scheduler": self.scheduler, "workers": self.workers, "threads_per_worker": 1}

    def worker_pids(self) -> dict[str, int]:
        """The process id of every worker, by address."""
        return dict(self.client.run(warm_up))

    def run(
        self,
        fn: Callable[[dict, Any], dict],
        tasks: Sequence[Task],
        on_result: Callable[[dict], None],
        on_failure: Callable[[Failure], None],
    ) -> None:
        """Run `fn(payload, result of the predecessor or None)` for every task, calling
        `on_result` with each result as it comes (any order). Predecessors come first in
        `tasks`. Ctrl-C cancels what is left and is raised again."""
        from distributed import as_completed

        tag = uuid.uuid4().hex[:10]
        futures: dict[int, Any] = {}
        index_of: dict[str, int] = {}
        for t in tasks:
            prev = futures.get(t.after) if t.after is not None else None
            fut = self.client.submit(fn, t.payload, prev, key=f"codesign-{tag}-{t.index}")
            futures[t.index] = fut
            index_of[fut.key] = t.index
        try:
            for fut in as_completed(list(futures.values())):
                try:
                    result = fut.result()
                except Exception as e:  # KilledWorker after too many deaths, cancelled, ...
                    on_failure(Failure(index_of[fut.key], f"{type(e).__name__}: {_one_line(e)}"))
                else:
                    on_result(result)
                fut.release()
        except BaseException:
            self.client.cancel(list(futures.values()), force=True)
            raise

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class InProcessEngine:
    """The same tasks one after the other in this process, without Dask: the baseline that
    benchmarks/studies.py measures the engine against (a predecessor's result is passed on as
    Dask would pass it)."""

    scheduler = "this process"

    def describe(self) -> dict[str, Any]:
        return {"scheduler": self.scheduler, "workers": 0, "threads_per_worker": 1}

    def run(
        self,
        fn: Callable[[dict, Any], dict],
        tasks: Sequence[Task],
        on_result: Callable[[dict], None],
        on_failure: Callable[[Failure], None],
    ) -> None:
        results: dict[int, dict] = {}
        for t in tasks:
            results[t.index] = fn(t.payload, results.get(t.after) if t.after is not None else None)
            on_result(results[t.index])
