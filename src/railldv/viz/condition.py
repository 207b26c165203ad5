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


def score_threshold(false_flag_rate: float) -> float:
    """The score above which a sleeper is flagged: the score is its p-value written as the
    |z| of one normal variable, so the threshold is Phi^-1(1 - alpha / 2) [sigma]."""
    return float(ndtri(1.0 - false_flag_rate / 2.0))


def plot_condition_line(table: pd.DataFrame, threshold: float, *, ax: Any = None,
                        naive: bool = True) -> Figure:
    """Anomaly score [sigma] against chainage [m]; flagged sleepers red, labelled."""
    grid = panels(None if ax is None else [ax], 1, 1, figsize=(11, 4), dpi=DPI)
    a = grid.axes[0, 0]
    x = table["chainage_m"].to_numpy()
    a.plot(x, table["anomaly_score"], color="#2b6cb0", lw=0.8, marker=".", ms=3,
           label="anomaly score (p-value as sigma)")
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
    a.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    if grid.own:
        grid.fig.subplots_adjust(left=0.07, right=0.74, bottom=0.14, top=0.9)
    return grid.finish("Sleeper condition along the line")


#: Features drawn as bars by :func:`plot_flagged_features`, the scored ones first.
BAR_FEATURES = ("quasi_static_m_s", "passage_db", "sleeper_db", "transfer_db", "vibration_db",
                "centroid_frequency", "dominant_frequency")
#: Most bar columns (the figure stays legible in the report's width).
MAX_BARS = 5


def plot_flagged_features(table: pd.DataFrame, features: tuple[str, ...], *,
                          max_sleepers: int = 6, neighbours: int = 6,
                          axes: Any = None) -> Figure:
    """The most anomalous flagged sleepers (rows) beside their +/- ``neighbours``.

    Columns: the difference to the neighbourhood median of up to :data:`MAX_BARS` of the
    :data:`BAR_FEATURES` in ``features``, in that order (levels in dB, frequencies in %,
    the quasi-static velocity in mm/s; the sleeper red, neighbours grey, against the
    distance along the line), and the band shares of the sleeper minus the neighbourhood
    median against band [dB] (``shape_*`` features).
    """
    flagged = table[table["flagged"]].nlargest(max_sleepers, "anomaly_score")
    bars = [f for f in BAR_FEATURES if f in features and f"diff_{f}" in table][:MAX_BARS]
    shapes = [f for f in features if f.startswith("shape_")]
    n_cols = max(len(bars) + (1 if shapes else 0), 1)
    n_rows = max(len(flagged), 1)
    grid = panels(axes, n_rows, n_cols, figsize=(2.8 * n_cols, 1.9 * n_rows + 0.9), dpi=DPI)
    chain = table["chainage_m"].to_numpy()
    spacing = float(np.median(np.diff(chain))) if chain.size > 1 else 1.0
    for r, row in enumerate(flagged.itertuples()):
        near = np.abs(chain - row.chainage_m) <= (neighbours + 0.5) * spacing
        part = table[near]
        offset = part["chainage_m"].to_numpy() - row.chainage_m
        colors = np.where(np.isclose(offset, 0.0), "#c53030", "#a0aec0")
        for c, name in enumerate(bars):
            a = grid.axes[r, c]
            values = _shown_values(name, part[f"diff_{name}"].to_numpy())
            a.bar(offset, values, width=0.7 * spacing, color=colors)
            a.axhline(0, color="k", lw=0.6)
            a.set_ylabel(f"{row.chainage_m:.1f} m\n{_unit(name)}" if c == 0 else _unit(name),
                         fontsize=8)
            if r == 0:
                a.set_title(_label(name), fontsize=9)
            if r == n_rows - 1:
                a.set_xlabel("distance along the line [m]", fontsize=8)
        if shapes:
            a = grid.axes[r, n_cols - 1]
            centres = [np.sqrt(np.prod([float(v) for v in
                                        s.removeprefix("shape_").removesuffix("hz").split("_")]))
                       for s in shapes]
            a.plot(centres, [getattr(row, f"diff_{s}") for s in shapes], "o-", color="#c53030",
                   label="this sleeper")
            a.axhline(0, color="#a0aec0", lw=1.2, label="neighbourhood median")
            a.set_xscale("log")
            a.set_ylabel("dB", fontsize=8)
            if r == 0:
                a.set_title("band shares vs neighbours", fontsize=9)
                a.legend(fontsize=7)
            if r == n_rows - 1:
                a.set_xlabel("band centre [Hz]", fontsize=8)
        for a in grid.axes[r]:
            a.tick_params(labelsize=7)
    if flagged.empty:
        grid.axes[0, 0].text(0.5, 0.5, "no sleeper flagged", ha="center", va="center",
                             transform=grid.axes[0, 0].transAxes)
    if grid.own:
        grid.fig.subplots_adjust(left=0.08, right=0.98, bottom=0.6 / (1.9 * n_rows + 0.9),
                                 top=1 - 0.6 / (1.9 * n_rows + 0.9), wspace=0.35, hspace=0.45)
    return grid.finish("Flagged sleepers (red) beside their neighbours: difference to the "
                       "neighbourhood median", fontsize=10)


def _label(name: str) -> str:
    from railldv.condition.reasons import feature_label

    return feature_label(name)


def _unit(name: str) -> str:
    from railldv.condition.features import feature_unit

    return {"ratio": "%", "m/s": "mm/s"}.get(feature_unit(name), "dB")


def _shown_values(name: str, diff: np.ndarray) -> np.ndarray:
    """A feature's difference to its neighbours in the unit of :func:`_unit`."""
    from railldv.condition.features import feature_unit

    unit = feature_unit(name)
    if unit == "ratio":
        return 100.0 * np.expm1(diff)  # log ratio -> percent
    return 1e3 * diff if unit == "m/s" else diff


def plot_campaign(detection: pd.DataFrame, *, axes: Any = None) -> Figure:
    """ROC AUC and top-k recall (columns) against speed, one line per defect kind and
    number of runs (dashed: the naive band-RMS z-score, with the most runs)."""
    grid = panels(axes, 1, 2, figsize=(11, 4.2), dpi=DPI)
    kinds = [k for k in detection["kind"].unique() if k != "all"]
    colors = dict(zip(kinds, ["#2b6cb0", "#c53030", "#38a169", "#d69e2e", "#805ad5",
                              "#718096"], strict=False))
    most = detection["n_runs"].max()
    for c, (col, label) in enumerate((("auc", "ROC AUC"), ("top_k_recall", "top-k recall"))):
        a = grid.axes[0, c]
        for kind in kinds:
            mine = detection[detection["kind"] == kind]
            for n_runs, style in ((1, ":"), (most, "-")):
                part = mine[(mine["method"] == "condition") & (mine["n_runs"] == n_runs)]
                if part.empty or (n_runs == 1 and most == 1 and style == ":"):
                    continue
                a.plot(part["speed_kmh"], part[col], style, marker="o", ms=4,
                       color=colors[kind],
                       label=f"{kind}, {n_runs} run{'s' if n_runs > 1 else ''}")
            naive = mine[(mine["method"] == "naive_rms") & (mine["n_runs"] == most)]
            a.plot(naive["speed_kmh"], naive[col], "--", color=colors[kind], alpha=0.45,
                   lw=1)
        a.set_xlabel("speed [km/h]")
        a.set_ylabel(label)
        a.set_ylim(0, 1.02)
        a.grid(alpha=0.3)
    grid.axes[0, 1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                           title="solid: most runs, dotted: 1 run,\ndashed: naive RMS z",
                           title_fontsize=7)
    if grid.own:
        grid.fig.subplots_adjust(left=0.07, right=0.78, bottom=0.13, top=0.88, wspace=0.25)
    return grid.finish("Detection of injected defects against speed")
