"""Run independent tasks serially, on local processes, or on a Dask cluster.

Results come back in task order whatever ran them, and every task carries its
own seed (see :mod:`railldv.rng`), so a study is bit-identical for any number
of workers. Task functions must be importable module-level functions (they are
pickled to worker processes).

Back-ends
---------
- ``workers=1`` (the default, for the API and every command): in this process (no
  pickling; easiest to debug).
- ``workers=N``, or ``None`` for all cores: a local process pool (spawned
  interpreters, so BLAS/numba thread state is never forked).
- ``scheduler="tcp://host:port"``: an existing ``dask.distributed`` scheduler.
- ``dask_local=N``: start a ``LocalCluster`` of N single-threaded workers.

One back-end for many calls
---------------------------
:func:`run_tasks` on a bare :class:`Execution` starts its back-end (pool or
cluster) and stops it again. Inside ``with open_execution(execution) as ex:``
one :class:`Session` (one process pool, or one Dask client and cluster) serves
every ``run_tasks(..., ex)`` call and :meth:`Session.submit`, so a batch of
recordings pays the start-up once and tasks of several recordings can be in
flight together.

Dead workers
------------
A local worker process that dies (killed, out of memory) breaks the whole pool:
the session starts a fresh pool and resubmits the unfinished tasks, at most
``Execution.retries`` times (default 1), then raises :class:`ParallelError`
saying so. On Dask the scheduler reschedules the tasks of a dead worker itself
(``distributed.scheduler.allowed-failures``); a task that keeps killing workers
ends in :class:`ParallelError`.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar

from railldv.errors import InvalidParameterError, ParallelError

T = TypeVar("T")
R = TypeVar("R")

Progress = Callable[[int, int], None]
OnResult = Callable[[int, Any], None]
"""``on_result(task_index, result)``: a result as it arrives (any order), not kept."""
"""Called as ``progress(done, total)`` after each finished task."""


@dataclass(frozen=True)
class Execution:
    """Where tasks run. See the module docstring for the back-ends."""

    workers: int | None = 1
    scheduler: str | None = None
    dask_local: int | None = None
    connect_timeout_s: float = 10.0
    retries: int = 1
    session: Session | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise InvalidParameterError(f"workers must be >= 1, got {self.workers}")
        if self.dask_local is not None and self.dask_local < 1:
            raise InvalidParameterError(f"dask_local must be >= 1, got {self.dask_local}")
        if self.scheduler is not None and self.dask_local is not None:
            raise InvalidParameterError("give either a scheduler address or dask_local, not both")
        if self.retries < 0:
            raise InvalidParameterError(f"retries must be >= 0, got {self.retries}")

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
    on_result: OnResult | None = None,
) -> list[R]:
    """Apply ``fn`` to every task and return the results in task order.

    With a live session (:func:`open_execution`) the tasks run on it; otherwise
    the back-end is started for this call only (one task, or ``workers=1``: in
    this process). With ``on_result`` each result is passed to it as it arrives
    instead of being kept (the list returned holds None), so the caller can fold
    the results into bounded memory.
    """
    execution = execution or Execution()
    tasks = list(tasks)
    if not tasks:
        return []
    if execution.session is not None:
        session = execution.session
        return session.gather(fn, tasks, [session.submit(fn, t) for t in tasks], progress,
                              on_result)
    if execution.kind == "serial" or (execution.kind == "processes" and len(tasks) == 1):
        return _run_serial(fn, tasks, progress, on_result)
    with open_execution(execution) as live:
        return run_tasks(fn, tasks, live, progress=progress, on_result=on_result)


def _keep(results: list[Any], i: int, value: Any, on_result: OnResult | None) -> None:
    """``results[i] = value``, or ``value`` to ``on_result`` (and None kept)."""
    if on_result is None:
        results[i] = value
    else:
        on_result(i, value)


def _run_serial(fn: Callable[[T], R], tasks: list[T], progress: Progress | None,
                on_result: OnResult | None = None) -> list[R]:
    results: list[Any] = [None] * len(tasks)
    for i, task in enumerate(tasks):
        _keep(results, i, fn(task), on_result)
        if progress:
            progress(i + 1, len(tasks))
    return results


@contextmanager
def open_execution(execution: Execution | None = None) -> Iterator[Execution]:
    """``execution`` with a live :class:`Session`, closed on exit (reused if already live)."""
    execution = execution or Execution()
    if execution.session is not None:
        yield execution
        return
    session = Session(execution)
    try:
        yield replace(execution, session=session)
    finally:
        session.close()


class _Deferred:
    """A serial "future": the task runs when its result is asked for (in this process)."""

    def __init__(self, fn: Callable[[Any], Any], task: Any) -> None:
        self.fn, self.task = fn, task

    def result(self) -> Any:
        return self.fn(self.task)


class Session:
    """A started back-end: nothing (serial), one process pool, or one Dask client."""

    def __init__(self, execution: Execution) -> None:
        self.execution = execution
        self.kind = execution.kind
        self.restarts = 0
        self._pool: ProcessPoolExecutor | None = None
        self._client: Any = None
        self._cluster: Any = None
        if self.kind == "dask":
            self._client, self._cluster = _dask_client(execution)
        elif self.kind == "processes":
            self._pool = self._new_pool()

    @property
    def client(self) -> Any:
        """The ``distributed.Client`` (Dask sessions), else None."""
        return self._client

    def _new_pool(self) -> ProcessPoolExecutor:
        context = multiprocessing.get_context("spawn")
        return ProcessPoolExecutor(max_workers=self.execution.resolved_workers,
                                   mp_context=context)

    def _restart_pool(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False)  # broken: its futures have all failed already
        self._pool = self._new_pool()
        self.restarts += 1

    def _submit_to_pool(self, fn: Callable[[T], R], task: T) -> Any:
        future = self._pool.submit(fn, task)
        future.railldv_pool = self._pool  # which pool a lost task was on (see gather)
        return future

    def submit(self, fn: Callable[[T], R], task: T) -> Any:
        """Start ``fn(task)``; returns a future (``.result()``), lazy for serial sessions."""
        if self.kind == "dask":
            return self._client.submit(fn, task, pure=False)
        if self.kind == "processes":
            try:
                return self._submit_to_pool(fn, task)
            except BrokenProcessPool:  # an earlier task killed a worker: start afresh
                self._restart_pool()
                return self._submit_to_pool(fn, task)
        return _Deferred(fn, task)

    def gather(self, fn: Callable[[T], R], tasks: list[T], futures: list[Any],
               progress: Progress | None = None,
               on_result: OnResult | None = None) -> list[R]:
        """Results of ``futures`` (from :meth:`submit` of ``tasks``) in task order.

        With ``on_result`` each result goes there as it arrives (see :func:`run_tasks`)
        and its entry of ``futures`` is set to None, so no future keeps it alive.

        Raises :class:`ParallelError` for a failing task (its index and error) and
        for workers that died more often than ``Execution.retries`` allows.
        """
        if self.kind == "dask":
            return self._gather_dask(futures, progress, on_result)
        if self.kind == "processes":
            try:
                return self._gather_processes(fn, tasks, futures, progress, on_result)
            except BaseException:
                for future in futures:  # a failed recording: do not finish its other tasks
                    if future is not None:
                        future.cancel()
                raise
        results: list[Any] = [None] * len(futures)
        for i, future in enumerate(futures):
            _keep(results, i, _result_or_raise(future.result, i), on_result)
            if on_result is not None:
                futures[i] = None
            if progress:
                progress(i + 1, len(futures))
        return results

    def _gather_processes(self, fn: Callable[[T], R], tasks: list[T], futures: list[Any],
                          progress: Progress | None, on_result: OnResult | None) -> list[R]:
        results: list[Any] = [None] * len(tasks)
        pending = dict(enumerate(futures))
        done = 0
        for attempt in range(self.execution.retries + 1):
            lost: list[int] = []
            current_pool_broke = False
            index = {f: i for i, f in pending.items()}
            for future in as_completed(index):
                i = index.pop(future)
                try:
                    value = future.result()
                except BrokenProcessPool:
                    lost.append(i)
                    current_pool_broke |= getattr(future, "railldv_pool", None) is self._pool
                    continue
                except Exception:
                    value = _result_or_raise(future.result, i)
                _keep(results, i, value, on_result)
                if on_result is not None:
                    futures[i] = pending[i] = None
                done += 1
                if progress:
                    progress(done, len(tasks))
            if not lost:
                return results
            if attempt == self.execution.retries:
                break
            if current_pool_broke:  # else an earlier gather has replaced that pool already
                self._restart_pool()
            pending = {i: self.submit(fn, tasks[i]) for i in sorted(lost)}
        raise ParallelError(
            f"a worker process died (killed, or out of memory) while running task "
            f"{min(lost)} ({len(lost)} task(s) unfinished, after {self.execution.retries} "
            "retry(ies)); run again to resume from the finished work, or use fewer workers")

    def _gather_dask(self, futures: list[Any], progress: Progress | None,
                     on_result: OnResult | None = None) -> list[Any]:
        from distributed import KilledWorker
        from distributed import as_completed as dask_as_completed

        index = {f.key: i for i, f in enumerate(futures)}
        results: list[Any] = [None] * len(futures)
        try:
            for done, future in enumerate(dask_as_completed(futures), start=1):
                i = index[future.key]
                try:
                    value = _result_or_raise(future.result, i)
                except KilledWorker as exc:
                    raise ParallelError(
                        f"task {i} killed the Dask worker(s) running it ({exc}); run again to "
                        "resume from the finished work") from None
                _keep(results, i, value, on_result)
                if on_result is not None:
                    futures[i] = None
                if progress:
                    progress(done, len(futures))
        except BaseException:
            for future in futures:
                if future is not None:
                    future.cancel()
            raise
        return results

    def close(self) -> None:
        """Stop the pool or close the client (and the LocalCluster it started)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def _result_or_raise(get: Callable[[], R], index: int) -> R:
    try:
        return get()
    except Exception as exc:
        from railldv.errors import RailLdvError

        if isinstance(exc, RailLdvError):
            raise
        if type(exc).__name__ == "KilledWorker":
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
