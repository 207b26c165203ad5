"""``railldv study``: the main job. Which separation setting, which speed, for my track and LDV."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from railldv.cli._common import (
    ConfigOption,
    DaskLocalOption,
    SchedulerOption,
    SetOption,
    WorkersOption,
    console,
    execution_from,
    resolve_config,
    work_bar,
)
from railldv.config import SIMULATION_PRESET


def study(
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")],
    config: ConfigOption = SIMULATION_PRESET,
    overrides: SetOption = None,
    speeds: Annotated[
        str | None,
        typer.Option(help="Speeds in km/h: start:stop:step (1:20:1) or a list (2,4,8)."),
    ] = None,
    sleepers: Annotated[int, typer.Option(help="Middle sleepers analysed per run.")] = 9,
    seeds: Annotated[int, typer.Option(help="Track and noise realisations per speed.")] = 1,
    seed: Annotated[int, typer.Option(help="Base seed of every random draw.")] = 0,
    quick: Annotated[
        bool, typer.Option("--quick", help="4 speeds and shorter sweeps: about 7 s of CPU once "
                           "the kernels are compiled; a first run compiles them first (~1 min "
                           "of CPU; 1-3 min on 2 busy cores).")
    ] = False,
    workers: WorkersOption = 1,
    scheduler: SchedulerOption = None,
    dask_local: DaskLocalOption = None,
) -> None:
    """Separation performance (Table 1), tuning (Fig. 7) and SNR against speed (Fig. 11a)."""
    from railldv.studies import StudySettings, quick_settings
    from railldv.studies.settings import middle_sleepers, parse_speeds
    from railldv.workflows import run_study

    cfg = resolve_config(config, overrides)
    chosen = {"n_sleepers": sleepers, "n_seeds": seeds, "seed": seed}
    if speeds is not None:
        chosen["speeds_kmh"] = parse_speeds(speeds)
    settings = _settings(quick, chosen, StudySettings, quick_settings)
    middle_sleepers(cfg.track.n_sleepers, settings.n_sleepers)  # fail before any work
    execution = execution_from(workers, scheduler, dask_local)
    n_tasks = len(settings.speeds_kmh) * settings.n_seeds
    console.print(f"study: {len(settings.speeds_kmh)} speeds × {settings.n_seeds} seed(s) × "
                  f"{settings.n_sleepers} sleepers on {execution.describe()}")
    with work_bar("simulating and separating", n_tasks) as update:
        result = run_study(cfg, settings, out, execution,
                           progress=lambda done, total: update(done))
    _print_summary(result, settings, out)


def _settings(quick, chosen, settings_cls, quick_fn):
    from pydantic import ValidationError

    from railldv.errors import InvalidParameterError, format_validation_error

    try:
        return quick_fn(**chosen) if quick else settings_cls(**chosen)
    except ValidationError as exc:
        raise InvalidParameterError(format_validation_error(exc, "invalid study settings"))\
            from None


def _print_summary(result, settings, out: Path) -> None:
    from railldv.studies.findings import study_findings

    table = Table(title="railldv study")
    table.add_column("result")
    table.add_column("value")
    for finding in study_findings(result, settings):
        table.add_row(finding.label, finding.text)
    if result.warnings:  # kept in the log, not printed
        table.add_row("warnings", f"{len(result.warnings)} distinct, in {out / 'study.json'}")
    table.add_row("report", str(out / "report.html"))
    console.print(table)
