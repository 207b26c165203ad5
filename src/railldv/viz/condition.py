"""Figures of the sleeper-condition assessment (``railldv assess``).

:func:`plot_condition_line`: the anomaly score along the line with the flagged sleepers
marked and the threshold; :func:`plot_flagged_features`: each flagged sleeper's features
beside its neighbours'.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from scipy.special import ndtri

from railldv.viz._axes import panels

if TYPE_CHECKING:
    from matplotlib.figure import Figure

DPI = 130


def score_threshold(false_flag_rate: float, n_features: int) -> float:
    """The score above which a sleeper with ``n_features`` scored features is flagged."""
    per_feature = -np.expm1(np.log1p(-false_flag_rate) / n_features)
    return float(ndtri(1.0 - per_feature / 2.0))


def plot_condition_line(table: pd.DataFrame, threshold: float, *, ax: Any = None,
                        naive: bool = True) -> Figure:
    """Anomaly score [sigma] against chainage [m]; flagged sleepers red, labelled."""
    grid = panels(None if ax is None else [ax], 1, 1, figsize=(11, 4), dpi=DPI)
    a = grid.axes[0, 0]
    x = table["chainage_m"].to_numpy()
    a.plot(x, table["anomaly_score"], color="#2b6cb0", lw=0.8, marker=".", ms=3,
           label="anomaly score (max |z| over the features)")
    if naive and "naive_rms_score" in table:
        a.plot(x, table["naive_rms_score"], color="#a0aec0", lw=0.7,
               label="naive band-RMS |z| (for comparison)")
    a.axhline(threshold, color="#c53030", ls="--", lw=1,
              label=f"flag threshold ({threshold:.2f})")
    flagged = table[table["flagged"]]
    a.scatter(flagged["chainage_m"], flagged["anomaly_score"], s=40, color="#c53030",
              zorder=3, label=f"flagged ({len(flagged)})")
    for row in flagged.nlargest(15, "anomaly_score").itertuples():
        a.annotate(f"{row.chainage_m:.1f} m", (row.chainage_m, row.anomaly_score),
                   textcoords="offset points", xytext=(4, 4), fontsize=8, color="#742a2a")
    a.set_xlabel("chainage [m]")
    a.set_ylabel("anomaly score [sigma]")
    a.set_ylim(bottom=0)
    a.grid(alpha=0.3)
    a.legend(fontsize=8, loc="upper right")
    return grid.finish("Sleeper condition along the line", tight_layout=True)


def plot_flagged_features(table: pd.DataFrame, features: tuple[str, ...], *,
                          max_sleepers: int = 6, neighbours: int = 6,
                          axes: Any = None) -> Figure:
    """For each of the most anomalous flagged sleepers (rows), each feature's difference to
    the neighbourhood median (columns; dB or log-ratio) over its +/- ``neighbours``."""
    flagged = table[table["flagged"]].nlargest(max_sleepers, "anomaly_score")
    n_rows = max(len(flagged), 1)
    grid = panels(axes, n_rows, len(features), figsize=(2.6 * len(features), 2.0 * n_rows + 0.6),
                  dpi=DPI, sharex="row")
    chain = table["chainage_m"].to_numpy()
    spacing = float(np.median(np.diff(chain))) if chain.size > 1 else 1.0
    for r, row in enumerate(flagged.itertuples()):
        near = np.abs(chain - row.chainage_m) <= (neighbours + 0.5) * spacing
        part = table[near]
        for c, name in enumerate(features):
            a = grid.axes[r, c]
            col = f"diff_{name}"
            values = part[col].to_numpy()
            if not name.endswith("_db") and not name.startswith("shape_"):
                values = 100.0 * np.expm1(values)  # log ratio -> percent
            centre = part["chainage_m"].to_numpy() == row.chainage_m
            colors = np.where(centre, "#c53030", "#718096")
            a.bar(part["chainage_m"] - row.chainage_m, values, width=0.7 * spacing,
                  color=colors)
            a.axhline(0, color="k", lw=0.6)
            if r == 0:
                a.set_title(_label(name), fontsize=9)
            a.set_ylabel(f"{row.chainage_m:.1f} m: {_unit(name)}" if c == 0 else _unit(name),
                         fontsize=8)
            a.tick_params(labelsize=7)
    for c in range(len(features)):
        grid.axes[n_rows - 1, c].set_xlabel("distance from the sleeper [m]", fontsize=8)
    if flagged.empty:
        grid.axes[0, 0].text(0.5, 0.5, "no sleeper flagged", ha="center", va="center",
                             transform=grid.axes[0, 0].transAxes)
    return grid.finish("Flagged sleepers (red) beside their neighbours: difference to the "
                       "neighbourhood median", tight_layout=True, fontsize=10)


def _label(name: str) -> str:
    from railldv.condition.reasons import feature_label

    return feature_label(name)


def _unit(name: str) -> str:
    return "dB" if name.endswith("_db") or name.startswith("shape_") else "%"
