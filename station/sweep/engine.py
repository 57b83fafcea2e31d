"""Where tasks run: in this process, on an in-process Dask ``LocalCluster``, or on a running
Dask scheduler. One small seam (:class:`Executor`) so that a study, a Monte Carlo comparison
or a tuning search is written once and runs on one laptop or a lab's machines unchanged.

    with open_executor(cluster=None, workers=2) as ex:      # LocalCluster, 2 worker processes
        for key, result in ex.map(run_task, {t.key: t for t in tasks}):
            ...

``workers=0`` runs in this process, one task after the other (no Dask needed). Dask is
imported only when asked for (the package's ``[cluster]`` extra). The LocalCluster listens on
127.0.0.1 only; a lost worker's tasks are rescheduled by Dask and a task that raises is
retried ``retries`` times before the error reaches the caller.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any, Protocol, TypeVar

T = TypeVar("T")
R = TypeVar("R")


class Executor(Protocol):
    """Runs a pure function over keyed payloads; yields (key, result) as each finishes."""

    description: str
    dashboard: str | None

    @property
    def workers(self) -> int: ...

    def map(self, fn: Callable[[T], R], payloads: Mapping[str, T]) -> Iterator[tuple[str, R]]: ...


class InProcessExecutor:
    """Every task in this process, in key order of ``payloads`` (deterministic, no Dask)."""

    description = "in-process"
    dashboard: str | None = None

    @property
    def workers(self) -> int:
        return 1

    def map(self, fn: Callable[[T], R], payloads: Mapping[str, T]) -> Iterator[tuple[str, R]]:
        for key, payload in payloads.items():
            yield key, fn(payload)


class DaskExecutor:
    """Tasks on a Dask distributed client (a LocalCluster we own, or a remote scheduler)."""

    def __init__(self, client: Any, description: str, *, retries: int = 2) -> None:
        self.client = client
        self.description = description
        self.retries = retries
        link = getattr(client, "dashboard_link", None)
        self.dashboard = link if link and _has_dashboard() else None

    @property
    def workers(self) -> int:
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    def worker_pids(self) -> dict[str, int]:
        """Worker address -> process id (the tests kill one mid-study)."""
        return dict(self.client.run(os.getpid))

    def map(self, fn: Callable[[T], R], payloads: Mapping[str, T]) -> Iterator[tuple[str, R]]:
        from distributed import as_completed

        if not payloads:
            return
        # Dask keys are global to the scheduler: callers reuse their own keys across calls
        # (every controller's chunk 0, every tuning round's group 0), so each call gets its own.
        call = f"{getattr(fn, '__name__', 'task')}-{uuid.uuid4().hex[:12]}"
        futures = {
            self.client.submit(fn, payload, key=f"{call}-{key}", retries=self.retries, pure=False): key
            for key, payload in payloads.items()
        }
        for future in as_completed(futures):
            key = futures[future]
            result = future.result()
            future.release()
            yield key, result


def _has_dashboard() -> bool:
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return False
    return True


def _dask_missing() -> RuntimeError:
    return RuntimeError(
        "Dask distributed is not installed: install the cluster extra (pip install -e '.[cluster]') "
        "or run in this process with --workers 0"
    )


def check_workers(workers: int | None) -> None:
    """ValueError naming ``--workers`` unless it is None, 0 or a positive count."""
    if workers is not None and workers < 0:
        raise ValueError(f"--workers {workers}: expected 0 (in this process) or a positive number of worker processes")


@contextmanager
def open_executor(cluster: str | None = None, workers: int | None = None, *, retries: int = 2) -> Iterator[Executor]:
    """``cluster`` a scheduler address (``tcp://HOST:8786``): use it. Otherwise ``workers``
    (default: the CPU count) worker processes of an in-process LocalCluster on 127.0.0.1;
    ``workers = 0``: this process, no Dask."""
    check_workers(workers)
    if cluster is None and workers == 0:
        yield InProcessExecutor()
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise _dask_missing() from None
    if cluster is not None:
        client = Client(cluster, timeout="10s")
        try:
            yield DaskExecutor(client, f"Dask scheduler {cluster}", retries=retries)
        finally:
            client.close()
        return
    n = workers if workers is not None else (os.cpu_count() or 1)
    local = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        # Always a free loopback port: None means distributed's default 8787, which two
        # clusters at once (two sweeps, two test workers) fight over.
        dashboard_address="127.0.0.1:0",
        silence_logs=40,  # errors only: workers' INFO lines would bury the progress bar
    )
    client = Client(local)
    try:
        yield DaskExecutor(client, f"LocalCluster, {n} worker process{'es' if n != 1 else ''} on 127.0.0.1", retries=retries)
    finally:
        client.close()
        local.close()
