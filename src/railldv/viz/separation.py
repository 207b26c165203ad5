"""Figure of one separation in the style of Figs. 8 and 10 of the paper."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from railldv.separation.method import Separation
from railldv.viz._axes import panels

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Resolution of the PNG ``railldv separate`` writes.
DPI = 120


def _spectrum(x: np.ndarray, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum (NaN samples set to 0)."""
    clean = np.nan_to_num(x, nan=0.0)
    amp = np.abs(np.fft.rfft(clean)) * 2.0 / max(clean.shape[0], 1)
    return np.fft.rfftfreq(clean.shape[0], 1.0 / fs_hz), amp


def plot_separation(sep: Separation, *, title: str = "", axes: Any = None) -> Figure:
    """Raw, imputed, vibration and noise (rows) in time [mm/s] and frequency (columns).

    ``axes``: 4 x 2 axes to draw into instead of a new 11 x 8.5 in figure (the title is
    then left to the caller); their figure is returned.
    """
    grid = panels(axes, 4, 2, figsize=(11, 8.5), dpi=DPI, sharex="col", layout="constrained")
    t_ms = np.arange(len(sep)) / sep.fs_hz * 1e3
    rows = (
        ("raw x0", sep.raw, "0.3"),
        ("imputed x1 (Steps 1-2)", sep.imputed, "#2b6cb0"),
        ("vibration x2", sep.vibration, "#2f855a"),
        ("noise xi", sep.noise, "#c53030"),
    )
    f_max = min(sep.fs_hz / 2, 5.0 * sep.params.f_high_hz)
    for (label, data, colour), (ax_t, ax_f) in zip(rows, grid.axes, strict=True):
        ax_t.plot(t_ms, data * 1e3, color=colour, lw=0.7)
        if data is sep.imputed:
            ax_t.plot(t_ms[sep.labelled], sep.imputed[sep.labelled] * 1e3, ".", ms=2,
                      color="#dd6b20", label="replaced samples")
            ax_t.legend(loc="upper right", fontsize=7)
        ax_t.set_ylabel(f"{label}\n[mm/s]", fontsize=8)
        freq, amp = _spectrum(data, sep.fs_hz)
        keep = freq <= f_max
        ax_f.plot(freq[keep], amp[keep] * 1e3, color=colour, lw=0.7)
        ax_f.set_ylabel("amplitude [mm/s]", fontsize=8)
        for f_cut in (sep.params.f_low_hz, sep.params.f_high_hz):
            if f_cut > 0:
                ax_f.axvline(f_cut, color="0.6", ls="--", lw=0.6)
    grid.axes[-1, 0].set_xlabel("time [ms]")
    grid.axes[-1, 1].set_xlabel("frequency [Hz]")
    p = sep.params
    return grid.finish(
        title or f"Separation: P = {p.spike_percent:g} %, ARIMA({p.ar_order}, {p.diff_order}, "
        f"{p.ma_order}), f_L = {p.f_low_hz:g} Hz, f_H = {p.f_high_hz:g} Hz",
        fontsize=10,
    )
