"""Shared CLI pieces: config options, progress bars, output folders."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, TypeVar

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text

from railldv.config import RailLdvConfig, load_config, parse_override
from railldv.parallel import Execution

# markup=False: paths and user text (e.g. "run[raw].h5") must never be parsed as rich markup.
console = Console(markup=False)
err_console = Console(stderr=True, markup=False)


def styled(label: str, style: str, message: object) -> Text:
    """``label`` in ``style`` followed by ``message`` as plain text (no markup parsing)."""
    return Text.assemble((label, style), " ", str(message))

T = TypeVar("T")

ConfigOption = Annotated[
    str,
    typer.Option(
        "--config",
        "-c",
        help="Preset name (vtrack, vtrack-lab, ballasted) or a TOML file.",
    ),
]
SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="Override one key, e.g. --set track.support_scatter=0 (repeatable).",
    ),
]


WorkersOption = Annotated[
    int,
    typer.Option(help="Local worker processes (default 1: serial in this process; 0: all cores)."),
]
SchedulerOption = Annotated[
    str | None, typer.Option(help="Address of a Dask scheduler, e.g. tcp://host:8786.")
]
DaskLocalOption = Annotated[
    int | None, typer.Option(help="Start a Dask LocalCluster with this many workers.")
]


def execution_from(workers: int = 1, scheduler: str | None = None,
                   dask_local: int | None = None) -> Execution:
    """The one mapping from the CLI's options to an :class:`Execution` (0 workers: all cores)."""
    return Execution(workers=None if workers == 0 else workers, scheduler=scheduler,
                     dask_local=dask_local)


def resolve_config(config: str, overrides: list[str] | None) -> RailLdvConfig:
    """Load ``config`` and apply ``--set`` overrides."""
    parsed = dict(parse_override(text) for text in overrides or [])
    return load_config(config, overrides=parsed or None)


@contextmanager
def progress_bar(description: str, total: float | None) -> Iterator[Progress]:
    """A rich progress bar on stderr; the task id is ``progress.tasks[0].id``."""
    progress = Progress(
        TextColumn("{task.description}", style="bold", markup=False),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=err_console,
        transient=False,
    )
    with progress:
        progress.add_task(description, total=total)
        yield progress


#: railldv's numba kernels (``cache=True``): compiled on a first run, then loaded from disk.
KERNEL_MODULES = ("railldv.dynamics.kernels", "railldv.dynamics.modal",
                  "railldv.speckle.kernels", "railldv.separation.filters",
                  "railldv.separation.spikes", "railldv.separation._lagged",
                  "railldv.separation._kalman", "railldv.separation._estimate")

#: What a progress bar says while the kernels compile.
COMPILING = "compiling kernels (first run only)"


def kernels_uncompiled(modules: Iterable[str] = KERNEL_MODULES) -> list[str]:
    """The ``modules`` none of whose disk-cached numba kernels is compiled yet, on disk
    (numba's cache index) or in this process: a run calling them compiles first, which
    takes minutes on a small machine. Empty once a run has compiled them. (Per module: a
    kernel only ever called from other kernels is compiled into them and gets no index.)"""
    import importlib

    missing = []
    for name in modules:
        kernels = [obj for obj in vars(importlib.import_module(name)).values()
                   if getattr(getattr(getattr(obj, "_cache", None), "_cache_file", None),
                              "_index_path", None) is not None]
        if kernels and not any(getattr(k, "signatures", None)
                               or os.path.exists(k._cache._cache_file._index_path)
                               for k in kernels):
            missing.append(name)
    return missing


@contextmanager
def work_bar(description: str, total: float | None,
             modules: Iterable[str] = KERNEL_MODULES) -> Iterator[Callable[..., None]]:
    """A progress bar for work that calls numba kernels; yields ``update(completed, total)``.

    While nothing is done and a kernel still has to be compiled, the bar says
    :data:`COMPILING` instead of sitting silently at 0 (a first run compiles for minutes)."""
    compiling = bool(kernels_uncompiled(modules))
    with progress_bar(f"{description}: {COMPILING}" if compiling else description,
                      total) as bar:
        task = bar.tasks[0].id
        state = {"compiling": compiling}

        def update(completed: float, total: float | None = None) -> None:
            if state["compiling"] and completed > 0:
                state["compiling"] = False
                bar.update(task, description=description)
            bar.update(task, completed=completed,
                       **({"total": total} if total is not None else {}))

        yield update


def track(items: Iterable[T], description: str, total: int | None = None) -> Iterator[T]:
    """Iterate over ``items`` with a progress bar."""
    with progress_bar(description, total) as progress:
        task = progress.tasks[0].id
        for item in items:
            yield item
            progress.advance(task)


def ensure_out_dir(out: Path) -> Path:
    """Create the output folder (parents too) and return it."""
    out.mkdir(parents=True, exist_ok=True)
    return out
