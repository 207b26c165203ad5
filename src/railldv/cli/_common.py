"""Shared CLI pieces: config options, progress bars, output folders."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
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
