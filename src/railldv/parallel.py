"""Run independent tasks serially, on local processes, or on a Dask cluster.

Results come back in task order whatever ran them, and every task carries its
own seed (see :mod:`railldv.rng`), so a study is bit-identical for any number
of workers. Task functions must be importable module-level functions (they are
pickled to worker processes).

Back-ends
---------
- ``workers=1``: in this process (no pickling; easiest to debug).
- ``workers=N`` (default: all cores): a local process pool (spawned
  interpreters, so BLAS/numba thread state is never forked).
- ``scheduler="tcp://host:port"``: an existing ``dask.distributed`` scheduler.
- ``dask_local=N``: start a ``LocalCluster`` of N single-threaded workers.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any, TypeVar

from railldv.errors import InvalidParameterError, ParallelError

T = TypeVar("T")
R = TypeVar("R")

Progress = Callable[[int, int], None]
"""Called as ``progress(done, total)`` after each finished task."""


@dataclass(frozen=True)
class Execution:
    """Where tasks run. See the module docstring for the back-ends."""

    workers: int | None = None
    scheduler: str | None = None
    dask_local: int | None = None
    connect_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise InvalidParameterError(f"workers must be >= 1, got {self.workers}")
        if self.dask_local is not None and self.dask_local < 1:
            raise InvalidParameterError(f"dask_local must be >= 1, got {self.dask_local}")
        if self.scheduler is not None and self.dask_local is not None:
            raise InvalidParameterError("give either a scheduler address or dask_local, not both")

    @property
    def kind(self) -> str:
        if self.scheduler is not None or self.dask_local is not None:
            return "dask"
        return "serial" if self.resolved_workers == 1 else "processes"

    @property
    def resolved_workers(self) -> int:
        return self.workers if self.workers is not None else (os.cpu_count() or 1)

    def describe(self) -> str:
        if self.scheduler is not None:
            return f"dask scheduler {self.scheduler}"
        if self.dask_local is not None:
            return f"dask LocalCluster with {self.dask_local} workers"
        n = self.resolved_workers
        return "serial" if n == 1 else f"{n} local processes"


def run_tasks(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    execution: Execution | None = None,
    *,
    progress: Progress | None = None,
) -> list[R]:
    """Apply ``fn`` to every task and return the results in task order."""
    execution = execution or Execution()
    tasks = list(tasks)
    if not tasks:
        return []
    if execution.kind == "dask":
        return _run_dask(fn, tasks, execution, progress)
    if execution.kind == "serial" or len(tasks) == 1:
        return _run_serial(fn, tasks, progress)
    return _run_processes(fn, tasks, min(execution.resolved_workers, len(tasks)), progress)


def _run_serial(fn: Callable[[T], R], tasks: list[T], progress: Progress | None) -> list[R]:
    results = []
    for i, task in enumerate(tasks):
        results.append(fn(task))
        if progress:
            progress(i + 1, len(tasks))
    return results


def _run_processes(
    fn: Callable[[T], R], tasks: list[T], workers: int, progress: Progress | None
) -> list[R]:
    results: list[Any] = [None] * len(tasks)
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
        for done, future in enumerate(as_completed(futures), start=1):
            results[futures[future]] = _result_or_raise(future.result, futures[future])
            if progress:
                progress(done, len(tasks))
    return results


def _result_or_raise(get: Callable[[], R], index: int) -> R:
    try:
        return get()
    except Exception as exc:
        from railldv.errors import RailLdvError

        if isinstance(exc, RailLdvError):
            raise
        raise ParallelError(f"task {index} failed: {type(exc).__name__}: {exc}") from exc


def _dask_client(execution: Execution):
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - dask is a core dependency
        raise ParallelError(
            "dask.distributed is not installed: pip install 'dask[distributed]'"
        ) from None
    if execution.scheduler is not None:
        try:
            return Client(execution.scheduler, timeout=f"{execution.connect_timeout_s}s"), None
        except (OSError, TimeoutError) as exc:
            raise ParallelError(
                f"cannot reach the Dask scheduler at {execution.scheduler} ({exc}); check the "
                "address and that 'dask scheduler' is running there"
            ) from None
        except ValueError as exc:
            raise ParallelError(
                f"bad Dask scheduler address {execution.scheduler!r}: {exc}"
            ) from None
    cluster = LocalCluster(
        n_workers=execution.dask_local,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
    )
    return Client(cluster), cluster


def _run_dask(
    fn: Callable[[T], R], tasks: list[T], execution: Execution, progress: Progress | None
) -> list[R]:
    from distributed import as_completed as dask_as_completed

    client, cluster = _dask_client(execution)
    try:
        futures = client.map(fn, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[Any] = [None] * len(tasks)
        for done, future in enumerate(dask_as_completed(futures), start=1):
            i = index[future.key]
            results[i] = _result_or_raise(future.result, i)
            if progress:
                progress(done, len(tasks))
        return results
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
