"""``railldv simulate``: one wheel pass over the track, written as HDF5 plus a PNG."""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Annotated

import typer

from railldv.cli._common import ConfigOption, SetOption, console, progress_bar, resolve_config
from railldv.config import SIMULATION_PRESET


def output_paths(out: Path) -> tuple[Path, Path]:
    """(run.h5, run.png): ``out`` itself if it ends in .h5, else files inside folder ``out``."""
    h5 = out if out.suffix.lower() in {".h5", ".hdf5"} else out / "run.h5"
    return h5, h5.with_suffix(".png")


def simulate(
    speed: Annotated[float, typer.Option("--speed", "-v", help="Train speed \\[km/h].")],
    out: Annotated[
        Path,
        typer.Option("--out", "-o", help="Output folder (writes run.h5 and run.png) or .h5 file."),
    ],
    config: ConfigOption = SIMULATION_PRESET,
    overrides: SetOption = None,
    seed: Annotated[
        int, typer.Option("--seed", help="Track seed (irregularity, support scatter).")
    ] = 0,
) -> None:
    """Simulate the train-track-LDV system at one speed (Section 2.1 of the paper)."""
    from railldv.dynamics import simulate_track
    from railldv.dynamics.convergence import ConvergenceWarning
    from railldv.synthetic.trackrun import write_track_run
    from railldv.units import check_speed_kmh
    from railldv.viz import save_figure
    from railldv.viz.dynamics import plot_run

    check_speed_kmh(speed)
    cfg = resolve_config(config, overrides)
    h5, png = output_paths(out)
    start = time.perf_counter()
    with progress_bar(f"simulating {speed:g} km/h", None) as bar:
        task = bar.tasks[0].id

        def report(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConvergenceWarning)
            run = simulate_track(cfg, speed, seed=seed, progress=report)
    for warning in caught:  # one line each, not Python's file:line form
        if issubclass(warning.category, ConvergenceWarning):
            console.print(f"warning: {warning.message}", style="yellow", highlight=False)
        else:
            warnings.warn_explicit(warning.message, warning.category, warning.filename,
                                   warning.lineno)
    elapsed = time.perf_counter() - start
    write_track_run(run, h5)
    save_figure(plot_run(run), png)
    clean = run.clean_sleepers
    console.print(
        f"sleepers free of end effects: {clean[0]}-{clean[-1]}" if clean.size else
        "no sleeper is free of end effects (start at the rail end: the entry transient "
        'lasts the pass); set simulation.x_start_m = "auto" for a clean start',
        highlight=False)
    console.print(
        f"{run.t.size - 1:,} steps ({run.n_modes} rail modes) in {elapsed:.2f} s; wrote {h5} "
        f"and {png}", highlight=False
    )
