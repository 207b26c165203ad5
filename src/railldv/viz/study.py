"""Figures of the speed studies in the style of the paper (Fig. 7, Table 1, Fig. 11a).

Each function takes the tables the study writes and returns a Figure
(``railldv study`` saves them with :func:`railldv.viz.save_figure`, cropped tight).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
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


def _rms_errors(ax: Any, x: Any, part: pd.DataFrame) -> None:
    """The two RMS errors; drawn once, named so, when they coincide: the separation splits
    x0 into x2 + xi, so the vibration's error is the noise's with its sign flipped."""
    vib = part["vibration_rms_error_m_s_mean"].to_numpy() * 1e3
    noise = part["noise_rms_error_m_s_mean"].to_numpy() * 1e3
    if np.allclose(vib, noise, rtol=1e-3, atol=1e-9):
        ax.plot(x, vib, marker="o", color="#6b46c1",
                label="vibration = noise\n(x0 = x2 + xi: equal errors)")
    else:
        ax.plot(x, vib, marker="o", label="vibration")
        ax.plot(x, noise, marker="s", linestyle="--", label="noise")
    ax.legend(fontsize=8)


def plot_tuning(tuning: pd.DataFrame, *, axes: Any = None) -> Figure:
    """Fig. 7: correlations, RMS errors and CPU time (rows) against P% and p_A (columns).

    ``axes``: 3 x 2 axes to draw into instead of a new 8.8 x 8.4 in figure (laid out so the
    right column's labels keep clear of the left column's panels).
    """
    grid = panels(axes, 3, 2, figsize=(8.8, 8.4), dpi=DPI, sharex="col", layout="constrained")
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
        ax.set_ylabel("correlation [-]")
        ax.legend(fontsize=8)
        ax = grid.axes[1, col]
        _rms_errors(ax, x, part)
        ax.set_ylabel("RMS error [mm/s]")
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


def _optimum(ax: Any, optimum: OptimalSpeed) -> None:
    """The optimal speed as a line and its bootstrap band as a shaded span (a band of one
    speed has no width: the line alone, and the legend says so)."""
    best = optimum.optimal_speed_kmh
    if optimum.band_low_kmh < optimum.band_high_kmh:
        ax.axvspan(optimum.band_low_kmh, optimum.band_high_kmh, color="#c6f6d5", alpha=0.7,
                   label=f"{round(100 * optimum.band_level)} % band "
                         f"{optimum.band_low_kmh:g}–{optimum.band_high_kmh:g} km/h")
        label = f"optimal speed {best:g} km/h"
    else:
        label = f"optimal speed {best:g} km/h\n(band: this speed only)"
    ax.axvline(best, color="#2f855a", lw=2, ls=":", label=label)


def plot_speed_characteristics(rows: pd.DataFrame, *, optimum: OptimalSpeed | None = None,
                               axes: Any = None) -> Figure:
    """Fig. 11a: RMS of full response, LDV fragment, speckle noise, and SNR against speed.

    ``optimum`` (the study's ``optimum``) marks the optimal speed and shades its bootstrap
    band. ``axes``: 2 x 2 axes to draw into instead of a new 9 x 6.6 in figure (legible at
    the width of the report).
    """
    grouped = rows.groupby("speed_kmh")
    mean, std = grouped.mean(numeric_only=True), grouped.std(numeric_only=True)
    speeds = mean.index.to_numpy()
    grid = panels(axes, 2, 2, figsize=(9, 6.6), dpi=DPI, sharex=True, layout="constrained")
    panel_specs = (
        ("rms_vibration_full_m_s", "sleeper response (±1.5 d_s)", 1e3),
        ("rms_vibration_ldv_m_s", "LDV fragment (vibration seen)", 1e3),
        ("rms_noise_m_s", "speckle noise", 1e3),
    )
    flat = grid.axes.ravel()
    for ax, (column, title, scale) in zip(flat, panel_specs, strict=False):
        ax.errorbar(speeds, mean[column] * scale, std[column] * scale, marker="o", capsize=3)
        ax.set_title(f"RMS, {title}", fontsize=10)
        ax.set_ylabel("RMS velocity [mm/s]")
    ax = flat[3]
    if optimum is not None:
        _optimum(ax, optimum)
    ax.errorbar(speeds, mean["snr_db"], std["snr_db"], marker="o", capsize=3, label="true")
    ax.errorbar(speeds, mean["snr_estimated_db"], std["snr_estimated_db"], marker="s",
                capsize=3, label="estimated by separation")
    ax.set_title("SNR (Eq. 13)", fontsize=10)
    ax.set_ylabel("SNR [dB]")
    ax.legend(fontsize=8)
    for ax in flat:
        ax.grid(alpha=0.3)
    for ax in grid.axes[-1]:
        ax.set_xlabel("speed [km/h]")
    return grid.finish("Speed-dependent characteristics, mean ± std over sleepers "
                       "(cf. Fig. 11a)")
