"""``railldv validate``: how close is the simulator to a recording (Fig. 5)?"""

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
    err_console,
    execution_from,
    styled,
)
from railldv.config import LAB_PRESET


def config_and_options(config: str, overrides: list[str] | None):
    """The config with its ``--set`` overrides, and the ``validation.*`` options."""
    from railldv.config import load_config, parse_override
    from railldv.validation.options import (
        resolve_validation_options,
        split_validation_overrides,
    )

    parsed = dict(parse_override(text) for text in overrides or [])
    config_overrides, option_overrides = split_validation_overrides(parsed)
    cfg = load_config(config, overrides=config_overrides or None)
    return cfg, resolve_validation_options(option_overrides)


def validate(
    recording: Annotated[Path, typer.Argument(help="Recording (.h5, format v1).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")],
    config: ConfigOption = LAB_PRESET,
    overrides: SetOption = None,
    force: Annotated[bool, typer.Option(
        "--force", help="Replace validation results already in --out.")] = False,
    workers: WorkersOption = 1,
    scheduler: SchedulerOption = None,
    dask_local: DaskLocalOption = None,
) -> None:
    """Compare a recording with the simulator at each of its speeds.

    Sleeper vibration (trackside accelerometers integrated to velocity) against the
    simulated sleeper velocity, and the speckle noise separated from the LDV against
    simulated noise. Writes validation.csv/.parquet, validation_bands.csv/.parquet,
    vibration.png, noise.png, report.html, config.toml, validation.toml,
    validation.json and VERSION. Options: --set validation.<key>=<value>
    (band_hz, noise_band_hz, speed_bin_kmh, simulated_sleeper, seed, ...).
    """
    from railldv.errors import RecordingError
    from railldv.report.validation import write_validation
    from railldv.validation.validate import validate_recording

    if not recording.is_file():
        raise RecordingError(f"{recording}: no such file")
    cfg, options = config_and_options(config, overrides)
    execution = execution_from(workers, scheduler, dask_local)
    console.print(f"validate: {recording.name}, preset {cfg.preset or 'custom'}, on "
                  f"{execution.describe()}", highlight=False)
    result = validate_recording(recording, cfg, options=options, execution=execution)
    if result.message:
        err_console.print(styled("note:", "bold yellow", result.message), highlight=False,
                          soft_wrap=True)
    paths = write_validation(result, out, force=force)
    s = result.summary()
    for _, row in result.table.iterrows():
        console.print(
            f"  {row.speed_kmh:6.2f} km/h: RMS ratio {row.rms_ratio:.3f}, spectral log dev "
            f"{row.spectral_log_deviation:.3f}; noise std dev {100 * row.noise_std_deviation:+.1f}"
            f" %, spectrum dev {100 * row.noise_spectrum_deviation:+.1f} %", highlight=False)
    if not len(result.table):
        console.print("  no speed with a trackside pass or enough noise segments")
    console.print(f"{s['n_speeds']} speed(s); report {paths['report']}", highlight=False)
