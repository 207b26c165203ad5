"""``railldv process``: recordings to per-sleeper vibration, noise and SNR, figures and report."""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path
from typing import Annotated

import typer

from railldv.cli._common import (
    COMPILING,
    ConfigOption,
    DaskLocalOption,
    SchedulerOption,
    SetOption,
    WorkersOption,
    console,
    err_console,
    execution_from,
    kernels_uncompiled,
    progress_bar,
    styled,
)
from railldv.config import PROCESS_PRESET

#: The kernels ``railldv process`` calls (the separation's).
SEPARATION = ("railldv.separation.filters", "railldv.separation.spikes",
              "railldv.separation._lagged", "railldv.separation._kalman",
              "railldv.separation._estimate")


def process(
    recordings: Annotated[list[Path], typer.Argument(help="Recordings (.h5, format v1).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder: one sub-folder "
                                                          "per recording.")],
    config: ConfigOption = PROCESS_PRESET,
    overrides: SetOption = None,
    db: Annotated[Path | None, typer.Option(
        "--db", help="Results database (default OUT/railldv.duckdb).")] = None,
    weighting: Annotated[str | None, typer.Option(
        "--weighting", help="adaptive (default: offset weights as wide as each centre's "
        "measured uncertainty), paper (Section 5.3's fixed Gaussian) or centre (Section 4).")
    ] = None,
    force: Annotated[bool, typer.Option(
        "--force", help="Reprocess recordings already complete with the same configuration "
                        "(default: skip them).")] = False,
    workers: WorkersOption = 1,
    scheduler: SchedulerOption = None,
    dask_local: DaskLocalOption = None,
) -> None:
    """Separate vibration and speckle noise per sleeper for each recording (Sections 4-5).

    Writes OUT/<slug>-<hash>/ (one folder per recording id: sleepers.parquet/.csv,
    figures, report.html, config.toml, process.toml, processing.json, VERSION) together
    with the recording's rows in the DuckDB database (--db: a DuckDB file or a new path;
    locked for the whole batch). Recordings already stored with the same configuration
    and file are skipped unless --force. A bad file prints one line and the others
    are still processed; the exit code is 2 if any file failed.
    """
    from railldv.config import parse_override
    from railldv.errors import StoreError
    from railldv.processing.options import resolve_options, split_overrides
    from railldv.processing.pipeline import resolve_config
    from railldv.results import check_database_path
    from railldv.workflows import process_recordings

    check_database_path(db if db is not None else out / "railldv.duckdb")  # before any work
    if out.exists() and not out.is_dir():
        raise StoreError(f"--out {out} is a file; give a folder (it is created if missing)")
    parsed = dict(parse_override(text) for text in overrides or [])
    config_overrides, process_overrides = split_overrides(parsed)
    cfg = resolve_config(config)
    if config_overrides:
        cfg = cfg.with_overrides(config_overrides)
    options = resolve_options(process_overrides, weighting=weighting)
    execution = execution_from(workers, scheduler, dask_local)
    console.print(f"process: {len(recordings)} recording(s), {options.weighting} weighting, "
                  f"preset {cfg.preset or 'custom'}, on {execution.describe()}")
    failed = 0
    # A bar only on a terminal: piped stderr keeps exactly one line per failed file.
    bar_context = progress_bar("starting", None) if err_console.is_terminal else nullcontext()
    # the separation kernels compile on a first run: the bar says so instead of sitting at 0
    compiling = {"now": err_console.is_terminal and bool(kernels_uncompiled(SEPARATION))}
    with bar_context as bar:
        current = {"name": ""}

        def on_start(path: Path) -> None:
            current["name"] = path.name
            if bar is not None:
                note = f": {COMPILING}" if compiling["now"] else ""
                bar.reset(bar.tasks[0].id, description=path.name + note, total=None,
                          completed=0)

        def on_progress(done: int, total: int) -> None:
            if bar is not None:
                if compiling["now"] and done > 0:
                    compiling["now"] = False
                    bar.update(bar.tasks[0].id, description=current["name"])
                bar.update(bar.tasks[0].id, completed=done, total=total)

        def on_done(outcome) -> None:
            nonlocal failed
            if outcome.status == "failed":
                failed += 1
                err_console.print(styled("error:", "bold red", outcome.message), highlight=False,
                                  soft_wrap=True)
            elif outcome.status == "skipped":
                console.print(f"{outcome.path}: skipped, {outcome.message} (--force to "
                              "redo)", highlight=False, soft_wrap=True)
            else:
                console.print(f"{outcome.path}: {outcome.message}", highlight=False,
                              soft_wrap=True)

        outcomes = process_recordings(recordings, cfg, out_dir=out, db_path=db,
                                      execution=execution, options=options, force=force,
                                      on_start=on_start, progress=on_progress,
                                      on_done=on_done)
    console.print(f"{len(outcomes) - failed} of {len(outcomes)} recording(s) done; database "
                  f"{db or out / 'railldv.duckdb'}")
    if failed:
        raise typer.Exit(code=2)
