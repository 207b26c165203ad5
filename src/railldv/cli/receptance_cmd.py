"""``railldv receptance``: the modelled track's point/transfer receptance, table + PNG."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from railldv.cli._common import ConfigOption, SetOption, console, resolve_config
from railldv.config import SIMULATION_PRESET


def receptance(
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder (receptance.csv, "
                                      ".parquet and .png).")],
    x: Annotated[float | None, typer.Option(
        "--x", help="Load position on the rail \\[m] (default: the middle sleeper).")] = None,
    response: Annotated[list[float] | None, typer.Option(
        "--response", help="Response position \\[m], repeatable (default: the load point).")
    ] = None,
    f_min: Annotated[float, typer.Option("--f-min", help="Lowest frequency \\[Hz].")] = 20.0,
    f_max: Annotated[float | None, typer.Option(
        "--f-max", help="Highest frequency \\[Hz] (default 1.5 f_pp).")] = None,
    n_freq: Annotated[int, typer.Option("--n-freq", help="Log-spaced frequencies.")] = 400,
    config: ConfigOption = SIMULATION_PRESET,
    overrides: SetOption = None,
    seed: Annotated[int | None, typer.Option(
        "--seed", help="Scattered supports of this track seed (default: nominal supports).")
    ] = None,
) -> None:
    """Point and transfer receptance of the modelled track (hammer-test comparison)."""
    import numpy as np
    import pandas as pd

    from railldv.dynamics.convergence import pinned_pinned_frequency_hz
    from railldv.dynamics.receptance import track_receptance
    from railldv.errors import InvalidParameterError
    from railldv.fileio import write_table
    from railldv.provenance import package_version
    from railldv.viz import save_figure
    from railldv.viz.receptance import plot_receptance

    cfg = resolve_config(config, overrides)
    f_pp = pinned_pinned_frequency_hz(cfg.rail, cfg.track)
    top = 1.5 * f_pp if f_max is None else f_max
    if not (0 < f_min < top) or n_freq < 2:
        raise InvalidParameterError(
            f"need 0 < --f-min < --f-max and --n-freq >= 2 (got {f_min}, {top}, {n_freq})")
    if x is None:
        x = (cfg.track.n_sleepers // 2 + 0.5) * cfg.track.sleeper_spacing_m
    f = np.geomspace(f_min, top, n_freq)
    rec = track_receptance(cfg, f, x, response_x_m=response or None, seed=seed)
    columns = {"frequency_hz": f}
    for col, xr in enumerate(rec.response_x_m):
        h = rec.receptance_m_per_n[:, col]
        columns[f"re_m_per_n_x{xr:.4f}"] = h.real
        columns[f"im_m_per_n_x{xr:.4f}"] = h.imag
        columns[f"db_re_1m_per_n_x{xr:.4f}"] = rec.magnitude_db[:, col]
    meta = {"config_toml": cfg.to_toml(), "railldv_version": package_version(),
            "load_x_m": repr(rec.load_x_m), "seed": repr(seed), "n_modes": str(rec.n_modes)}
    paths = write_table(pd.DataFrame(columns), out, "receptance", metadata=meta)
    png = save_figure(plot_receptance(rec), Path(out) / "receptance.png")
    point = np.abs(rec.receptance_m_per_n[:, 0])
    peak = f[int(np.argmax(point))]
    console.print(
        f"receptance at x = {rec.response_x_m[0]:.4g} m (force at {rec.load_x_m:.4g} m, "
        f"{rec.n_modes} modes): {point[0]:.3g} m/N at {f[0]:.3g} Hz, largest "
        f"{point.max():.3g} m/N at {peak:.4g} Hz; f_pp = {f_pp:.4g} Hz; wrote "
        f"{paths['csv']} and {png}", highlight=False)
