"""Figures of a validation run, in the style of Fig. 5 of the paper.

One row per speed: the time trace (left) and its spectrum (right), measured beside
simulated. :func:`plot_vibration_comparison` shows the speeds with a trackside
measurement, :func:`plot_noise_comparison` those with enough speckle-noise segments;
:func:`vibration_speeds` and :func:`noise_speeds` say which those are (a figure with
no rows cannot be drawn, so ``railldv validate`` then writes none).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from railldv.validation.validate import SpeedSpectra, ValidationResult
from railldv.viz._axes import panels

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Resolution of ``vibration.png`` and ``noise.png``.
DPI = 110


def vibration_speeds(result: ValidationResult) -> list[SpeedSpectra]:
    """The speeds with a measured (trackside) sleeper vibration."""
    return [s for s in result.spectra if s.vib_measured is not None]


def noise_speeds(result: ValidationResult) -> list[SpeedSpectra]:
    """The speeds with a measured speckle-noise spectrum."""
    return [s for s in result.spectra if s.noise_measured is not None]


def _rows_figure(shown: list[SpeedSpectra], draw_row: Callable[[Any, SpeedSpectra], None],
                 axes: Any, what: str) -> Figure:
    """One row of two axes per entry of ``shown`` (time trace, spectrum)."""
    if not shown:
        raise ValueError(f"no speed has a measured {what} to draw")
    grid = panels(axes, len(shown), 2, figsize=(11, 3.2 * len(shown)), dpi=DPI)
    for row, sp in zip(grid.axes, shown, strict=True):
        draw_row(row, sp)
        row[0].legend(fontsize=8)
    return grid.finish(tight_layout=True)


def plot_vibration_comparison(result: ValidationResult, *, axes: Any = None) -> Figure:
    """Sleeper velocity [mm/s] and its ASD, measured (trackside) vs simulated (Fig. 5a-b).

    ``axes``: len(vibration_speeds(result)) x 2 axes instead of a new 11 in wide figure.
    Raises ValueError when no speed has a trackside measurement.
    """
    lo, hi = result.options.resolved_band_hz(result.config)

    def draw(row, sp: SpeedSpectra) -> None:
        for data, label in ((sp.vib_window_measured, "measured (trackside)"),
                            (sp.vib_window_simulated, "simulated")):
            row[0].plot(np.arange(data.size) / result.fs_hz, data * 1e3, lw=0.8, label=label)
        row[0].set(xlabel="time in window [s]", ylabel="velocity [mm/s]",
                   title=f"{sp.speed_kmh:.1f} km/h: sleeper velocity")
        keep = (sp.vib_freq_hz >= lo / 2) & (sp.vib_freq_hz <= hi * 1.5)
        row[1].semilogy(sp.vib_freq_hz[keep], sp.vib_measured[keep], lw=0.8, label="measured")
        row[1].semilogy(sp.vib_freq_hz[keep], sp.vib_simulated[keep], lw=0.8, label="simulated")
        row[1].axvspan(lo, hi, color="0.9", zorder=0)
        row[1].set(xlabel="frequency [Hz]", ylabel="ASD [m/s/√Hz]", title="spectrum (band shaded)")

    return _rows_figure(vibration_speeds(result), draw, axes, "sleeper vibration")


def plot_noise_comparison(result: ValidationResult, *, axes: Any = None) -> Figure:
    """Separated speckle noise [mm/s] of one segment and the mean ASD (Fig. 5c-d).

    ``axes``: len(noise_speeds(result)) x 2 axes instead of a new 11 in wide figure.
    Raises ValueError when no speed has measured noise segments.
    """
    band = result.options.noise_band_hz

    def draw(row, sp: SpeedSpectra) -> None:
        for data, label in ((sp.noise_example_measured, "separated from measurement"),
                            (sp.noise_example_simulated, "separated from simulation")):
            row[0].plot(np.arange(data.size) / result.fs_hz, data * 1e3, lw=0.6, label=label)
        row[0].set(xlabel="time in segment [s]", ylabel="noise [mm/s]",
                   title=f"{sp.speed_kmh:.1f} km/h: speckle noise (one segment)")
        keep = (sp.noise_freq_hz >= band[0]) & (sp.noise_freq_hz <= band[1])
        row[1].plot(sp.noise_freq_hz[keep], sp.noise_measured[keep], lw=0.8, label="measured")
        row[1].plot(sp.noise_freq_hz[keep], sp.noise_simulated[keep], lw=0.8, label="simulated")
        row[1].set(xlabel="frequency [Hz]", ylabel="mean ASD [m/s/√Hz]", title="mean spectrum")

    return _rows_figure(noise_speeds(result), draw, axes, "speckle noise")
