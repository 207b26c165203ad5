"""Figure of one separation in the style of Figs. 8 and 10 of the paper."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from railldv.fileio import atomic_path
from railldv.separation.method import Separation


def _spectrum(x: np.ndarray, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum (NaN samples set to 0)."""
    clean = np.nan_to_num(x, nan=0.0)
    amp = np.abs(np.fft.rfft(clean)) * 2.0 / max(clean.shape[0], 1)
    return np.fft.rfftfreq(clean.shape[0], 1.0 / fs_hz), amp


def plot_separation(sep: Separation, path: str | Path, title: str = "") -> Path:
    """Raw, imputed, vibration and noise in time (mm/s) and frequency; written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t_ms = np.arange(len(sep)) / sep.fs_hz * 1e3
    rows = (
        ("raw x0", sep.raw, "0.3"),
        ("imputed x1 (Steps 1-2)", sep.imputed, "#2b6cb0"),
        ("vibration x2", sep.vibration, "#2f855a"),
        ("noise xi", sep.noise, "#c53030"),
    )
    fig, axes = plt.subplots(4, 2, figsize=(11, 8.5), sharex="col", constrained_layout=True)
    f_max = min(sep.fs_hz / 2, 5.0 * sep.params.f_high_hz)
    for (label, data, colour), (ax_t, ax_f) in zip(rows, axes, strict=True):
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
    axes[-1, 0].set_xlabel("time [ms]")
    axes[-1, 1].set_xlabel("frequency [Hz]")
    p = sep.params
    fig.suptitle(
        title or f"Separation: P = {p.spike_percent:g} %, ARIMA({p.ar_order}, {p.diff_order}, "
        f"{p.ma_order}), f_L = {p.f_low_hz:g} Hz, f_H = {p.f_high_hz:g} Hz",
        fontsize=10,
    )
    dest = Path(path)
    with atomic_path(dest) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return dest
