"""Figures of the speed studies in the style of the paper (Fig. 7, Table 1, Fig. 11a).

Each function takes the tables the study writes and returns a Figure
(``railldv study`` saves them with :func:`railldv.viz.save_figure`, cropped tight).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pandas as pd

from railldv.viz._axes import panels

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from railldv.studies.analysis import OptimalSpeed

#: Resolution of the study's PNGs (``tuning.png``, ``table1.png``, ``snr_vs_speed.png``).
DPI = 130

_METHOD_STYLE = {
    "separation": {"color": "#2b6cb0", "marker": "o", "label": "paper's method (Steps 1-3)"},
    "robust": {"color": "#d53f8c", "marker": "P", "label": "railldv default (robust)"},
    "raw": {"color": "#9b2c2c", "marker": "x", "label": "raw"},
    "direct": {"color": "#dd6b20", "marker": "s", "label": "direct (Step 3 only)"},
    "median": {"color": "#718096", "marker": "v", "label": "median filter"},
    "wavelet": {"color": "#38a169", "marker": "^", "label": "wavelet denoising"},
    "hampel": {"color": "#805ad5", "marker": "D", "label": "Hampel filter"},
}


def plot_tuning(tuning: pd.DataFrame, *, axes: Any = None) -> Figure:
    """Fig. 7: correlations, RMS errors and CPU time (rows) against P% and p_A (columns).

    ``axes``: 3 x 2 axes to draw into instead of a new 10 x 9 in figure.
    """
    grid = panels(axes, 3, 2, figsize=(10, 9), dpi=DPI, sharex="col")
    for col, (sweep, xlabel) in enumerate(
        (("spike_percent", "P% (p_A = 20)"), ("ar_order", "p_A (P% = 25)"))
    ):
        part = tuning[tuning["sweep"] == sweep].sort_values(sweep)
        x = part[sweep]
        ax = grid.axes[0, col]
        ax.errorbar(x, part["vibration_corr_mean"], part["vibration_corr_std"], marker="o",
                    label="vibration", capsize=3)
        ax.errorbar(x, part["noise_corr_mean"], part["noise_corr_std"], marker="s",
                    label="noise", capsize=3)
        ax.set_ylabel("correlation")
        ax.legend()
        ax = grid.axes[1, col]
        ax.plot(x, part["vibration_rms_error_mean"] * 1e3, marker="o", label="vibration")
        ax.plot(x, part["noise_rms_error_mean"] * 1e3, marker="s", label="noise")
        ax.set_ylabel("RMS error [mm/s]\n(equal: x0 = x2 + xi)")
        ax.legend()
        ax = grid.axes[2, col]
        ax.plot(x, part["cpu_time_s_mean"] * 1e3, marker="o", color="k")
        ax.set_ylabel("CPU time per segment [ms]")
        ax.set_xlabel(xlabel)
    for ax in grid.axes.flat:
        ax.grid(alpha=0.3)
    return grid.finish("Separation performance against its parameters (cf. Fig. 7)")


def plot_performance(performance: pd.DataFrame, paper: pd.DataFrame | None, *,
                     axes: Any = None) -> Figure:
    """Table 1 as a figure: correlation against speed per method, the paper's beside ours.

    ``axes``: two axes (vibration, noise) to draw into instead of a new 11 x 4.2 in figure.
    """
    grid = panels(axes, 1, 2, figsize=(11, 4.2), dpi=DPI, sharey=True)
    row = grid.axes[0]
    for ax, quantity in zip(row, ("vibration", "noise"), strict=True):
        for method, part in performance.groupby("method"):
            style = _METHOD_STYLE.get(str(method), {"label": str(method)})
            ax.errorbar(part["speed_kmh"], part[f"{quantity}_corr_mean"],
                        part[f"{quantity}_corr_std"], capsize=2, linewidth=1, **style)
        if paper is not None:
            ax.errorbar(paper["speed_kmh"], paper[f"{quantity}_corr_mean"],
                        paper[f"{quantity}_corr_std"], color="k", linestyle="--", marker=".",
                        capsize=2, label="paper, Table 1")
        ax.set_title(f"{quantity} vs truth")
        ax.set_xlabel("speed [km/h]")
        ax.grid(alpha=0.3)
    row[0].set_ylabel("Pearson correlation")
    row[1].legend(fontsize=8, loc="lower right")
    return grid.finish("Separation performance against speed (cf. Table 1, Fig. 7a)")


def plot_speed_characteristics(rows: pd.DataFrame, *, optimum: OptimalSpeed | None = None,
                               axes: Any = None) -> Figure:
    """Fig. 11a: RMS of full response, LDV fragment, speckle noise, and SNR against speed.

    ``optimum`` (the study's ``optimum``) shades the optimal speed band. ``axes``: four
    axes to draw into instead of a new 15 x 3.8 in figure.
    """
    grouped = rows.groupby("speed_kmh")
    mean, std = grouped.mean(numeric_only=True), grouped.std(numeric_only=True)
    speeds = mean.index.to_numpy()
    grid = panels(axes, 1, 4, figsize=(15, 3.8), dpi=DPI)
    row = grid.axes[0]
    panel_specs = (
        ("rms_vibration_full", "sleeper response (±1.5 d_s) [mm/s]", 1e3),
        ("rms_vibration_ldv", "LDV fragment [mm/s]", 1e3),
        ("rms_noise", "speckle noise [mm/s]", 1e3),
    )
    for ax, (column, title, scale) in zip(row, panel_specs, strict=False):
        ax.errorbar(speeds, mean[column] * scale, std[column] * scale, marker="o", capsize=3)
        ax.set_title(f"RMS, {title}", fontsize=9)
    ax = row[3]
    ax.errorbar(speeds, mean["snr_db"], std["snr_db"], marker="o", capsize=3, label="true")
    ax.errorbar(speeds, mean["snr_db_estimated"], std["snr_db_estimated"], marker="s",
                capsize=3, label="estimated by separation")
    if optimum is not None:
        ax.axvspan(optimum.band_low_kmh, optimum.band_high_kmh, color="#c6f6d5",
                   alpha=0.6, label="optimal speed band")
    ax.set_title("SNR [dB] (Eq. 13)", fontsize=9)
    ax.legend(fontsize=7)
    for ax in row:
        ax.set_xlabel("speed [km/h]")
        ax.grid(alpha=0.3)
    return grid.finish("Speed-dependent characteristics, mean ± std over sleepers "
                       "(cf. Fig. 11a)", tight_layout=True)
