"""``railldv calibrate``: fit track parameters to a recording's trackside accelerometers."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from railldv.cli._common import (
    ConfigOption,
    DaskLocalOption,
    SchedulerOption,
    SetOption,
    WorkersOption,
    console,
    execution_from,
)
from railldv.cli.validate_cmd import config_and_options
from railldv.config import LAB_PRESET


def calibrate(
    recording: Annotated[Path, typer.Argument(help="Recording (.h5) with /trackside.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Calibrated config TOML to write.")],
    params: Annotated[str, typer.Option(
        "--params", help="Comma-separated: k_r, k_s, c_r, c_s or dotted config keys.")
    ] = "k_r,k_s,c_r,c_s",
    config: ConfigOption = LAB_PRESET,
    overrides: SetOption = None,
    bound_factor: Annotated[float, typer.Option(
        help="Each parameter stays within \\[p0 / f, p0 * f].")] = 4.0,
    max_evaluations: Annotated[int, typer.Option(help="Objective evaluations at most.")] = 30,
    force: Annotated[bool, typer.Option("--force", help="Overwrite --out.")] = False,
    workers: WorkersOption = 1,
    scheduler: SchedulerOption = None,
    dask_local: DaskLocalOption = None,
) -> None:
    """Fit track parameters so the simulated sleeper responses match the trackside ones.

    Bounded least squares in log-parameters over the log band spectra and RMS of all
    speeds (support scatter 0, fixed seed). Prints the fitted values with their
    relative uncertainty and which ones the data do not identify, and writes a config
    TOML (preset plus the fitted keys) that the other commands take with --config.
    """
    from railldv.errors import RecordingError, StoreError
    from railldv.fileio import write_text_atomic
    from railldv.validation.calibrate import calibrate as run_calibration

    if not recording.is_file():
        raise RecordingError(f"{recording}: no such file")
    if out.exists() and not force:
        raise StoreError(f"{out} exists; choose another --out or pass --force to overwrite it")
    cfg, options = config_and_options(config, overrides)
    names = tuple(p.strip() for p in params.split(",") if p.strip())
    execution = execution_from(workers, scheduler, dask_local)
    console.print(f"calibrate: {recording.name}, parameters {', '.join(names)}, on "
                  f"{execution.describe()}", highlight=False)
    result = run_calibration(recording, names, cfg, options=options, execution=execution,
                             bound_factor=bound_factor, max_evaluations=max_evaluations)
    for _, row in result.table().iterrows():
        flag = "" if row.identifiable else f"  NOT IDENTIFIABLE ({row.note})"
        console.print(f"  {row.parameter:>4} = {row.fitted:.4g} (x{row.ratio:.3f} of "
                      f"{row.initial:.4g}) +/- {100 * row.relative_uncertainty:.1f} %{flag}",
                      highlight=False)
    console.print(f"RMS residual {result.rms_residual_initial:.4f} -> {result.rms_residual:.4f}"
                  f" (ln units, {result.n_residuals} residuals, {result.n_evaluations} "
                  f"evaluations; {result.message})", highlight=False)
    write_text_atomic(out, result.config_toml(cfg.preset))
    console.print(f"wrote {out}", highlight=False)
