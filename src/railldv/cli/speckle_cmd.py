"""``railldv speckle``: simulate speckle-translation noise, write HDF5 and a figure."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from railldv.cli._common import ConfigOption, SetOption, console, progress_bar, resolve_config
from railldv.config import SIMULATION_PRESET

# Show a progress bar when the run spans more internal steps than this.
_PROGRESS_STEPS = 4_000_000


def speckle(
    speed: Annotated[float, typer.Option("--speed", help="Vehicle speed \\[km/h].")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output HDF5 file (.h5).")],
    duration: Annotated[float, typer.Option("--duration", help="Signal length \\[s].")] = 0.1,
    config: ConfigOption = SIMULATION_PRESET,
    overrides: SetOption = None,
    seed: Annotated[int, typer.Option(help="Seed of the speckle pattern.")] = 0,
    task: Annotated[int, typer.Option(help="Task key, e.g. the sleeper index.")] = 0,
    fs: Annotated[
        float | None, typer.Option("--fs", help="Output rate [Hz] (default ldv.sampling_rate_hz).")
    ] = None,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace an existing output file.")
    ] = False,
) -> None:
    """Speckle noise of a train-borne LDV (Section 2.1): HDF5 dataset 'noise' [m/s] + PNG."""
    from railldv.errors import StoreError
    from railldv.io.hdf5 import write_datasets
    from railldv.provenance import package_version
    from railldv.speckle import simulate_speckle, speckle_geometry
    from railldv.units import check_positive
    from railldv.viz import save_figure
    from railldv.viz.speckle import plot_speckle_noise

    if out.exists() and not overwrite:
        raise StoreError(f"{out} exists; choose another --out or pass --overwrite")
    cfg = resolve_config(config, overrides)
    fs_hz = check_positive("--fs", cfg.ldv.sampling_rate_hz if fs is None else fs)
    steps = check_positive("--duration", duration) * speckle_geometry(
        cfg.speckle, speed
    ).internal_rate_hz
    if steps > _PROGRESS_STEPS:
        with progress_bar("speckle translation", round(duration * fs_hz)) as bar:
            task_id = bar.tasks[0].id
            noise = simulate_speckle(
                cfg, speed, duration, fs_hz=fs_hz, seed=seed, task=task,
                progress=lambda done, _total: bar.update(task_id, completed=done),
            )
    else:
        noise = simulate_speckle(cfg, speed, duration, fs_hz=fs_hz, seed=seed, task=task)
    attrs = {"unit": "m/s", "fs_hz": fs_hz, "speed_kmh": float(speed), "seed": seed,
             "task": task, "config_toml": cfg.to_toml(), "railldv_version": package_version()}
    write_datasets(out, {"noise": noise}, dataset_attrs={"noise": attrs}, overwrite=overwrite)
    figure = save_figure(plot_speckle_noise(noise, fs_hz, speed), out.with_suffix(".png"))
    rms = float((noise**2).mean() ** 0.5)
    console.print(f"speckle noise: {noise.size} samples at {fs_hz:g} Hz, {speed:g} km/h, "
                  f"RMS {rms * 1e3:.3g} mm/s -> {out} and {figure}")
