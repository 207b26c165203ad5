"""``railldv bench``: measured throughput, each row beside a baseline timed in the same run.

A suite is a module in this package with ``run(quick: bool) -> list[BenchRow]``
and is listed in :data:`SUITES`. Timings take the best of several repeats
after a warm-up call (numba compilation is reported separately where it
matters), on one core unless a row says otherwise.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field

# suite name -> module
SUITES: dict[str, str] = {
    "dynamics": "railldv.bench.dynamics",
    "speckle": "railldv.bench.speckle",
    "recordings": "railldv.bench.recordings",
    "separation": "railldv.bench.separation",
    "study": "railldv.bench.study",
    "scale": "railldv.bench.scale",
    "condition": "railldv.bench.condition",
}


@dataclass
class BenchRow:
    """One benchmark result.

    ``throughput`` is in ``unit`` (e.g. "steps/s"); ``baseline`` is the same
    quantity for the straightforward implementation measured in the same run,
    and ``ratio`` = throughput / baseline.
    """

    suite: str
    name: str
    throughput: float
    unit: str
    baseline: float | None = None
    baseline_name: str = ""
    seconds: float | None = None
    notes: str = ""
    extra: dict[str, float] = field(default_factory=dict)

    @property
    def ratio(self) -> float | None:
        if self.baseline is None or self.baseline <= 0:
            return None
        return self.throughput / self.baseline


def best_time(fn: Callable[[], object], *, repeat: int = 5, min_total_s: float = 0.2) -> float:
    """Best wall time of ``fn()`` over ``repeat`` runs (more runs while under ``min_total_s``)."""
    return best_wall_and_cpu(fn, repeat=repeat, min_total_s=min_total_s)[0]


def best_wall_and_cpu(fn: Callable[[], object], *, repeat: int = 5,
                      min_total_s: float = 0.2) -> tuple[float, float]:
    """(best wall time, best CPU time of this thread) of ``fn()``, as :func:`best_time`.

    On a shared machine the CPU time is the steadier of the two: it leaves out the
    time other processes held the core (not their cache and memory traffic).
    """
    return best_wall_and_cpu_interleaved({"": fn}, rounds=repeat, min_total_s=min_total_s)[""]


def best_wall_and_cpu_interleaved(fns: dict[str, Callable[[], object]], *, rounds: int = 9,
                                  min_total_s: float = 1.0) -> dict[str, tuple[float, float]]:
    """:func:`best_wall_and_cpu` of each of ``fns``, their runs taken in turn: ``rounds``
    rounds (more while all of them together took under ``min_total_s``), each running
    every callable once. A slow spell of a shared machine (seconds long: the same kernel
    10-30 % slower, measured) then falls on all of them alike, where timed one after the
    other it fell on whichever ran then; the rows compare like with like."""
    best = {name: (float("inf"), float("inf")) for name in fns}
    total = 0.0
    runs = 0
    while runs < rounds or (total < min_total_s and runs < 50 * rounds):
        for name, fn in fns.items():
            start, start_cpu = time.perf_counter(), time.thread_time()
            fn()
            elapsed, cpu = time.perf_counter() - start, time.thread_time() - start_cpu
            best[name] = (min(best[name][0], elapsed), min(best[name][1], cpu))
            total += elapsed
        runs += 1
    return best


def run_suites(names: list[str] | None = None, *, quick: bool = False) -> list[BenchRow]:
    """Run the named suites (all by default) and return their rows."""
    from railldv.errors import InvalidParameterError

    chosen = list(SUITES) if not names else names
    unknown = [n for n in chosen if n not in SUITES]
    if unknown:
        raise InvalidParameterError(
            f"unknown bench suite(s) {', '.join(unknown)}; choose from {', '.join(SUITES)}"
        )
    rows: list[BenchRow] = []
    for name in chosen:
        module = importlib.import_module(SUITES[name])
        rows.extend(module.run(quick=quick))
    return rows
