"""Warnings of a run go into its log file, not the terminal (one mechanism for every run).

A run (``railldv process``: a recording; ``railldv study``: the whole study) records the
warnings raised while it computes and writes (:func:`captured_warnings`), in the driver
and in its tasks wherever they run: a task wrapped in :class:`Capturing` records its
own warnings and returns them as lines with its result, because a worker process's
warnings would otherwise reach the worker's terminal. :func:`warning_lines` turns both
into the distinct lines with counts that the run's JSON (``processing.json``,
``study.json``) keeps under ``warnings``.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, TypeVar

T = TypeVar("T")
R = TypeVar("R")

#: Distinct warning lines a run's log keeps.
MAX_LINES = 100

_COUNT = re.compile(r"^(.*) \[x(\d+)\]$")


@contextmanager
def captured_warnings() -> Iterator[list[warnings.WarningMessage]]:
    """Record every warning raised inside (each occurrence: ``"always"``), print none."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield caught


def warning_lines(caught: Sequence[warnings.WarningMessage | str]) -> list[str]:
    """Captured warnings (or lines of them) as distinct lines with counts, at most 100.

    A line already counted (``"... [x3]"``, e.g. from a task) adds its count.
    """
    counts: dict[str, int] = {}
    for w in caught:
        if isinstance(w, str):
            found = _COUNT.match(w)
            line, n = (found.group(1), int(found.group(2))) if found else (w, 1)
        else:
            line, n = (f"{w.category.__name__}: {' '.join(str(w.message).split())} "
                       f"({Path(w.filename).name}:{w.lineno})"), 1
        counts[line] = counts.get(line, 0) + n
    return [line if n == 1 else f"{line} [x{n}]"
            for line, n in list(counts.items())[:MAX_LINES]]


@dataclass(frozen=True)
class Captured(Generic[R]):
    """A task's result and the warning lines it raised."""

    result: R
    warnings: tuple[str, ...]


@dataclass(frozen=True)
class Capturing(Generic[T, R]):
    """``fn`` as a task that records its warnings (picklable when ``fn`` is module level)."""

    fn: Callable[[T], R]

    def __call__(self, task: T) -> Captured[R]:
        with captured_warnings() as caught:
            result = self.fn(task)
        return Captured(result, tuple(warning_lines(caught)))

