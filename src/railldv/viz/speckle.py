"""Figure of a speckle-noise signal: time trace and spectrum, as in Fig. 5c-d."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from railldv.viz._axes import panels

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Resolution of the PNG ``railldv speckle`` writes.
DPI = 120


def amplitude_spectrum(x: np.ndarray, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum 2 |X(f)| / N (Hann window, coherent gain corrected)."""
    window = np.hanning(x.size) if x.size > 1 else np.ones(1)
    spectrum = np.abs(np.fft.rfft(x * window)) * 2.0 / window.sum()
    return np.fft.rfftfreq(x.size, 1.0 / fs_hz), spectrum


def plot_speckle_noise(noise_m_s: np.ndarray, fs_hz: float, speed_kmh: float, *,
                       axes: Any = None) -> Figure:
    """The noise in time [mm/s] (top) and its amplitude spectrum over kHz (bottom).

    ``axes``: two axes (time, spectrum) to draw into instead of a new 9 x 6.5 in figure;
    their figure is returned.
    """
    grid = panels(axes, 2, 1, figsize=(9, 6.5), dpi=DPI)
    ax_t, ax_f = grid.axes[:, 0]
    t_ms = np.arange(noise_m_s.size) / fs_hz * 1e3
    freq, amp = amplitude_spectrum(noise_m_s, fs_hz)
    ax_t.plot(t_ms, noise_m_s * 1e3, lw=0.6, color="#9b2c2c")
    ax_t.set_xlabel("time [ms]")
    ax_t.set_ylabel("speckle noise [mm/s]")
    rms = float(np.sqrt(np.mean(noise_m_s**2)))
    ax_t.set_title(f"simulated speckle noise at {speed_kmh:g} km/h (RMS {rms * 1e3:.3g} mm/s)")
    ax_f.semilogy(freq[1:] / 1e3, amp[1:] * 1e3, lw=0.6, color="#2b6cb0")
    ax_f.set_xlabel("frequency [kHz]")
    ax_f.set_ylabel("amplitude [mm/s]")
    ax_f.set_xlim(0, fs_hz / 2e3)
    return grid.finish(tight_layout=True)
