"""Figures of a processed recording, in the style of the paper.

- :func:`plot_speed_spectrum`: Fig. 9c-d, speed per sleeper and the spectrum strip
  of the imputed signal x1 per sleeper, with f_L, f_H and the dominant frequency.
- :func:`plot_sleeper_details`: Fig. 10, two sleepers (lowest and highest speed):
  raw, imputed, vibration and noise in time and frequency.
- :func:`plot_speed_boxplots`: Fig. 11b-c, box plots of RMS vibration, RMS noise
  and SNR per speed bin (sleepers near reference objects and without result left out).
- :func:`plot_trackside`: Fig. 8-style check, LDV-separated vibration against the
  trackside velocity per instrumented sleeper.
- :func:`plot_along_line`: SNR, centre uncertainty and weight width per sleeper against
  the position along the line (chainage in km; the sleeper number without one).
- :func:`plot_synthetic_truth`: a synthetic recording's ground truth at a glance.

Each returns a Figure and draws into caller's axes when given ``axes``;
``railldv process`` saves them with :func:`railldv.viz.save_figure` (the speed-spectrum figure
cropped tight, the others, laid out by ``tight_layout``, at their own size).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from railldv.processing.combine import MAX_STRIP_COLUMNS, strip_edges
from railldv.processing.summary import in_statistics
from railldv.viz._axes import panels
from railldv.viz._envelope import pixel_envelope

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Resolution of the PNGs of a processed recording and of ``railldv synth-recording``.
DPI = 120

# MAX_STRIP_COLUMNS: columns of the spectrum strip image at most, more than the 11 in x
# 120 dpi figure has pixels, so a longer recording's strip is averaged to this many
# columns before drawing (by the run as its blocks arrive, or by strip_levels).


def _level_db(amplitude_m_s: np.ndarray) -> np.ndarray:
    amp = np.asarray(amplitude_m_s, float) * 1e3
    with np.errstate(divide="ignore", invalid="ignore"):
        return 20 * np.log10(np.where(amp > 0, amp, np.nan))


def strip_levels(spectra: np.ndarray, max_columns: int = MAX_STRIP_COLUMNS) -> np.ndarray:
    """The strip in dB re 1 mm/s, (columns, frequencies): one column per sleeper, or, for
    more than ``max_columns`` sleepers, ``max_columns`` columns of consecutive sleepers
    (sizes differing by at most one), each the level of their mean amplitude (sleepers
    without a spectrum left out). Works one column at a time: no full-size copies."""
    n = spectra.shape[0]
    if n <= max_columns:
        return _level_db(spectra)
    edges = strip_edges(n, max_columns)
    out = np.empty((max_columns, spectra.shape[1]))
    for i in range(max_columns):
        amp = np.asarray(spectra[edges[i]:edges[i + 1]], float)
        amp = np.where(amp > 0, amp, np.nan)
        count = np.isfinite(amp).sum(axis=0)
        mean = np.divide(np.nansum(amp, axis=0), count, out=np.full(amp.shape[1], np.nan),
                         where=count > 0)
        out[i] = _level_db(mean)
    return out


def _column_lines(number: np.ndarray, speed_kmh: np.ndarray,
                  dominant_hz: np.ndarray) -> dict[str, np.ndarray]:
    """What the speed line and the dominant-frequency dots draw: every sleeper, or for more
    than :data:`MAX_STRIP_COLUMNS` sleepers, per strip column the mean speed with its range
    and the median dominant frequency (a point per pixel column, not per sleeper)."""
    n = len(number)
    if n <= MAX_STRIP_COLUMNS:
        return {"number": number, "speed": speed_kmh, "dominant": dominant_hz}
    edges = strip_edges(n)
    starts = edges[:-1]
    counts = np.diff(edges)
    dominant = np.full(len(starts), np.nan)
    for i, (a, b) in enumerate(zip(starts, edges[1:], strict=True)):
        part = dominant_hz[a:b]
        if np.isfinite(part).any():
            dominant[i] = np.nanmedian(part)
    return {"number": (number[starts] + number[edges[1:] - 1]) / 2,
            "speed": np.add.reduceat(speed_kmh, starts) / counts,
            "speed_low": np.minimum.reduceat(speed_kmh, starts),
            "speed_high": np.maximum.reduceat(speed_kmh, starts), "dominant": dominant}


def plot_speed_spectrum(sleepers: pd.DataFrame, spectra: np.ndarray, freq_hz: np.ndarray,
                        f_low_hz: float, f_high_hz: float, *, title: str = "",
                        axes: Any = None) -> Figure:
    """Fig. 9c-d: speed per sleeper (top) and the spectrum of x1 per sleeper (bottom).

    ``spectra`` [m/s] is (sleepers, frequencies), drawn in dB re 1 mm/s with a colour bar
    beside both axes (more than :data:`MAX_STRIP_COLUMNS` sleepers: averaged to that many
    columns, :func:`strip_levels`). ``axes``: two axes (speed, spectrum) instead of a new
    11 x 6 in figure.
    """
    grid = panels(axes, 2, 1, figsize=(11, 6), dpi=DPI, sharex=True,
                  gridspec_kw={"height_ratios": [1, 2.2]})
    top, bottom = grid.axes[:, 0]
    number = sleepers["sleeper"].to_numpy()
    lines = _column_lines(number, sleepers["speed_kmh"].to_numpy(),
                          sleepers["dominant_frequency_hz"].to_numpy())
    if "speed_low" in lines:  # more sleepers than columns: the range of each column
        top.fill_between(lines["number"], lines["speed_low"], lines["speed_high"],
                         color="#2b6cb0", alpha=0.3, lw=0, label="range per column")
        top.legend(loc="upper right", fontsize=8)
    top.plot(lines["number"], lines["speed"], color="#2b6cb0", lw=1.2)
    top.set_ylabel("speed [km/h]")
    top.grid(alpha=0.3)
    level = strip_levels(spectra)
    finite = level[np.isfinite(level)]
    vmax = float(np.percentile(finite, 99.5)) if finite.size else 0.0
    image = bottom.imshow(level.T, origin="lower", aspect="auto", cmap="viridis",
                          extent=(number[0] - 0.5, number[-1] + 0.5, freq_hz[0], freq_hz[-1]),
                          vmin=vmax - 40, vmax=vmax, interpolation="nearest")
    for f in (f_low_hz, f_high_hz):
        if f > 0:
            bottom.axhline(f, color="w", lw=0.8, ls="--")
    bottom.plot(lines["number"], lines["dominant"], ".", color="#fc8181", ms=3,
                label="dominant frequency in [f_L, f_H]"
                + (" (median per column)" if "speed_low" in lines else ""))
    bottom.set_ylabel("frequency [Hz]")
    bottom.set_xlabel("sleeper number")
    bottom.legend(loc="upper right", fontsize=8)
    # The colour bar is part of the content (it gives the levels their unit), so it is
    # drawn on caller's axes too.
    top.figure.colorbar(image, ax=[top, bottom], label="amplitude of x1 [dB re 1 mm/s]", pad=0.01)
    return grid.finish(title or "Speed and spectrum of the imputed signal per sleeper "
                       "(cf. Fig. 9c-d)")


def _spectrum(x: np.ndarray, fs_hz: float, f_max_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude spectrum [same unit as x], zero-padded at least 8x (to a power of two: an
    8x length with a large prime factor took a slow FFT): a smooth curve through the DFT."""
    finite = np.where(np.isfinite(x), x, 0.0)
    n_fft = 1 << max(3, math.ceil(math.log2(8 * max(len(x), 1))))
    spec = np.abs(np.fft.rfft(finite - finite.mean(), n_fft)) * 2 / max(len(x), 1)
    freq = np.fft.rfftfreq(n_fft, 1 / fs_hz)
    keep = (freq > 0) & (freq <= f_max_hz)
    return freq[keep], spec[keep]


#: Signals of Fig. 10: attribute of the Separation, legend label, colour, time panel.
DETAIL_PARTS = (("raw", "raw x0", "#a0aec0", 0), ("noise", "noise xi", "#dd6b20", 0),
                ("imputed", "imputed x1", "#2b6cb0", 1), ("vibration", "vibration x2",
                                                         "#c53030", 1))


def plot_sleeper_details(details: list[dict[str, Any]], *, axes: Any = None) -> Figure:
    """Fig. 10: per chosen sleeper, raw and noise, imputed and vibration, and their spectra.

    The vibration is often ten times smaller than the speckle noise, so it has its own
    time panel (with the imputed signal it is separated from) instead of lying hidden under
    the noise. Each entry of ``details`` has ``sleeper``, ``speed_kmh``, ``time_s`` and a
    ``separation`` (:class:`railldv.separation.Separation`). ``axes``: len(details) x 3
    axes (raw and noise, imputed and vibration, spectra per sleeper) instead of a new
    12 in wide figure. A segment longer than the figure is wide in pixels is drawn as its
    envelope per pixel column (:func:`~railldv.viz._envelope.pixel_envelope`).
    """
    grid = panels(axes, len(details), 3, figsize=(12, 3.4 * len(details)), dpi=DPI)
    columns = math.ceil(grid.fig.bbox.width)  # no panel is wider than the figure
    for row, item in zip(grid.axes, details, strict=True):
        sep, t = item["separation"], item["time_s"]
        peak = 0.0
        for name, label, colour, panel in DETAIL_PARTS:
            x = np.asarray(getattr(sep, name), float)
            # raw wide underneath, noise thin on top: where they differ the grey shows
            width = {"raw": 1.8, "noise": 0.6, "imputed": 0.7, "vibration": 1.2}[name]
            row[panel].plot(*pixel_envelope((t - t[0]) * 1e3, x * 1e3, columns), lw=width,
                            color=colour, label=label,
                            zorder=3 if name in ("vibration", "noise") else 2)
            freq, spec = _spectrum(x, sep.fs_hz, 2.5 * sep.params.f_high_hz)
            row[2].semilogy(freq, spec * 1e3, lw=1.1 if name == "vibration" else 0.8,
                            color=colour, label=label, zorder=3 if name == "vibration" else 2)
            peak = max(peak, float(spec.max()) * 1e3 if spec.size else 0.0)
        for f in (sep.params.f_low_hz, sep.params.f_high_hz):
            if f > 0:
                row[2].axvline(f, color="k", lw=0.6, ls="--")
        if peak > 0:
            row[2].set_ylim(peak * 1e-4, peak * 2)
        title = f"sleeper {item['sleeper']} at {item['speed_kmh']:.1f} km/h"
        row[0].set_title(f"{title}: raw signal and noise", fontsize=10)
        row[1].set_title("imputed signal and separated vibration", fontsize=10)
        row[2].set_title("amplitude spectra (dashed: f_L, f_H)", fontsize=10)
        for ax in row[:2]:
            ax.set_xlabel("time in segment [ms]")
            ax.set_ylabel("velocity [mm/s]")
            ax.legend(fontsize=7, loc="upper right")
        row[2].set_xlabel("frequency [Hz]")
        row[2].set_ylabel("amplitude [mm/s]")
        row[2].legend(fontsize=7, loc="upper right", ncol=2)
        for ax in row:
            ax.grid(alpha=0.3)
    return grid.finish("Separation of two sleepers: lowest and highest speed (cf. Fig. 10)",
                       tight_layout=True)


def usable_rows(sleepers: pd.DataFrame) -> pd.DataFrame:
    """Sleepers for the statistics: a result, and not next to a reference object."""
    return sleepers[in_statistics(sleepers["flags"].to_numpy())]


def speed_bins(speed_kmh: np.ndarray, width_kmh: float) -> np.ndarray:
    """Centre of each speed's bin: bins are [k w, (k + 1) w) [km/h]."""
    return (np.floor(np.asarray(speed_kmh, float) / width_kmh) + 0.5) * width_kmh


def plot_speed_boxplots(sleepers: pd.DataFrame, width_kmh: float, *,
                        axes: Any = None) -> Figure:
    """Fig. 11b-c: RMS vibration, RMS noise and SNR per speed bin (box plots).

    Sleepers without a result or next to a reference object are left out; the title counts
    both. Boxes span the quartiles, whiskers 1.5 IQR; the key names the median line and the
    mean marker. ``axes``: three axes instead of a new 12.5 x 4 in figure.
    """
    from matplotlib.lines import Line2D

    rows = usable_rows(sleepers)
    bins = speed_bins(rows["speed_kmh"].to_numpy(), width_kmh)
    centres = np.unique(bins)
    grid = panels(axes, 1, 3, figsize=(12.5, 4), dpi=DPI)
    quantities = (("rms_vibration_m_s", "RMS sleeper vibration", "RMS velocity [mm/s]", 1e3),
                  ("rms_noise_m_s", "RMS speckle noise", "RMS velocity [mm/s]", 1e3),
                  ("snr_db", "SNR (Eq. 13)", "SNR [dB]", 1.0))
    median_style = {"color": "#dd6b20", "linewidth": 1.5}
    mean_style = {"marker": "^", "markerfacecolor": "#2f855a", "markeredgecolor": "#2f855a",
                  "markersize": 6}
    for ax, (column, title, ylabel, scale) in zip(grid.axes[0], quantities, strict=True):
        values = rows[column].to_numpy() * scale
        data = [values[(bins == c) & np.isfinite(values)] for c in centres]
        if centres.size:
            ax.boxplot(data, positions=centres, widths=0.7 * width_kmh, showmeans=True,
                       manage_ticks=False, flierprops={"markersize": 3},
                       medianprops=median_style, meanprops=mean_style)
        ax.set_xlabel("speed [km/h]")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    key = [Line2D([], [], **median_style, label="median"),
           Line2D([], [], linestyle="none", **mean_style, label="mean"),
           Line2D([], [], color="k", lw=1, label="box: quartiles; whiskers: 1.5 IQR"),
           Line2D([], [], color="k", marker="o", linestyle="none", markersize=3,
                  markerfacecolor="none", label="beyond the whiskers")]
    grid.axes[0, 0].legend(handles=key, fontsize=7, loc="upper left")
    left_out = len(sleepers) - len(rows)
    return grid.finish(f"Speed-dependent characteristics, {len(rows)} of {len(sleepers)} "
                       f"sleepers ({left_out} without a result or near a reference object left "
                       f"out), {width_kmh:g} km/h bins (cf. Fig. 11b-c)", tight_layout=True)


def line_position(sleepers: pd.DataFrame) -> tuple[np.ndarray, str]:
    """(x, axis label): chainage [km] when every sleeper has one, else the sleeper number."""
    chainage = sleepers["chainage_m"].to_numpy(float) if "chainage_m" in sleepers else None
    if chainage is not None and chainage.size and np.all(np.isfinite(chainage)):
        return chainage / 1e3, "position along the line, chainage [km]"
    return sleepers["sleeper"].to_numpy(float), "sleeper number (no chainage given)"


def plot_along_line(sleepers: pd.DataFrame, *, title: str = "", axes: Any = None) -> Figure:
    """SNR (top) and the centre's position uncertainty with the weight width used (bottom)
    per sleeper, against chainage; sleepers flagged NO_RESULT or NEAR_REFERENCE in grey.
    ``axes``: two axes instead of a new 11 x 5 in figure."""
    grid = panels(axes, 2, 1, figsize=(11, 5), dpi=DPI, sharex=True,
                  gridspec_kw={"height_ratios": [2, 1]})
    top, bottom = grid.axes[:, 0]
    x, label = line_position(sleepers)
    bad = ~in_statistics(sleepers["flags"].to_numpy())  # as the statistics leave them out
    snr = sleepers["snr_db"].to_numpy(float)
    top.plot(x[~bad], snr[~bad], ".", color="#2b6cb0", ms=4, label="sleeper")
    if bad.any():
        top.plot(x[bad], snr[bad], ".", color="#a0aec0", ms=4,
                 label="near a reference / no result")
    top.set_ylabel("SNR (Eq. 13) [dB]")
    top.grid(alpha=0.3)
    top.legend(loc="upper right", fontsize=8)
    bottom.plot(x, sleepers["position_uncertainty_m"].to_numpy(float) * 1e3, color="#c53030",
                lw=1.0, label="centre uncertainty (1 sigma)")
    bottom.plot(x, sleepers["weight_width_m"].to_numpy(float) * 1e3, color="#2f855a", lw=1.0,
                ls="--", label="offset-weight width used")
    bottom.set_ylabel("along track [mm]")
    bottom.set_xlabel(label)
    bottom.grid(alpha=0.3)
    bottom.legend(loc="upper right", fontsize=8)
    return grid.finish(title or "SNR and centre uncertainty along the line", tight_layout=True)


def plot_trackside(trackside: pd.DataFrame, *, axes: Any = None) -> Figure:
    """Correlation of LDV vibration and trackside velocity, and their RMS, per sleeper.

    ``axes``: two axes (correlation, RMS) instead of a new 12 x 4 in figure.
    """
    grid = panels(axes, 1, 2, figsize=(12, 4), dpi=DPI)
    left, right = grid.axes[0]
    left.plot(trackside["speed_kmh"], trackside["correlation"], "o", label="centre segment")
    left.plot(trackside["speed_kmh"], trackside["correlation_weighted"], "x",
              label="weighted over offset segments")
    left.set_ylim(-1.05, 1.05)
    left.set_xlabel("speed [km/h]")
    left.set_ylabel("Pearson correlation")
    left.set_title("LDV vibration x2 vs trackside velocity (cf. Fig. 8)", fontsize=10)
    left.legend(fontsize=8)
    right.plot(trackside["rms_trackside_velocity"] * 1e3,
               trackside["rms_vibration_centre"] * 1e3, "o")
    top = float(np.nanmax(np.r_[trackside["rms_trackside_velocity"],
                                trackside["rms_vibration_centre"], 1e-6])) * 1e3
    right.plot([0, top], [0, top], "k--", lw=0.8)
    right.set_xlabel("RMS trackside velocity in [f_L, f_H] [mm/s]")
    right.set_ylabel("RMS LDV vibration x2 [mm/s]")
    right.set_title("centre segment", fontsize=10)
    for ax in (left, right):
        ax.grid(alpha=0.3)
    return grid.finish(tight_layout=True)


def plot_synthetic_truth(recording: Any, *, excerpt_s: float = 0.5, axes: Any = None) -> Figure:
    """A synthetic recording at a glance: speed, true RMS and SNR per sleeper, an LDV excerpt.

    ``axes``: four axes instead of a new 11 x 9 in figure.
    """
    truth = recording.truth
    number = np.arange(len(np.asarray(truth["speed_kmh"])))
    grid = panels(axes, 4, 1, figsize=(11, 9), dpi=DPI)
    panel = grid.axes[:, 0]
    panel[0].plot(number, truth["speed_kmh"], color="#2b6cb0")
    panel[0].set_ylabel("speed [km/h]")
    panel[1].plot(number, np.asarray(truth["rms_vibration"]) * 1e3, label="sleeper vibration")
    panel[1].plot(number, np.asarray(truth["rms_noise"]) * 1e3, label="speckle noise")
    panel[1].set_ylabel("RMS, centre segment [mm/s]")
    panel[1].legend(fontsize=8)
    panel[2].plot(number, truth["snr_db"], label="centre segment")
    panel[2].plot(number, truth["snr_db_weighted"], label="9 offsets, Gaussian weights")
    panel[2].set_ylabel("true SNR [dB]")
    panel[2].set_xlabel("sleeper number")
    panel[2].legend(fontsize=8)
    ldv = recording.ldv_velocity
    centre = float(np.asarray(truth["ldv_sleeper_times_s"])[len(number) // 2])
    lo = max(0, int((centre - excerpt_s / 2 - ldv.t0_s) * ldv.fs_hz))
    hi = min(ldv.n_samples, lo + int(excerpt_s * ldv.fs_hz))
    panel[3].plot(ldv.times_s(lo, hi), ldv.read(lo, hi) * 1e3, lw=0.4, color="#4a5568")
    panel[3].set_xlabel("time, LDV clock [s]")
    panel[3].set_ylabel("LDV velocity [mm/s]")
    for ax in panel:
        ax.grid(alpha=0.3)
    return grid.finish(f"synthetic recording {recording.recording_id}: ground truth",
                       tight_layout=True)
