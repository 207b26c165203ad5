"""Figure of a speckle-noise signal: time trace and spectrum, as in Fig. 5c-d."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from railldv.fileio import atomic_path


def amplitude_spectrum(x: np.ndarray, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum 2 |X(f)| / N (Hann window, coherent gain corrected)."""
    window = np.hanning(x.size) if x.size > 1 else np.ones(1)
    spectrum = np.abs(np.fft.rfft(x * window)) * 2.0 / window.sum()
    return np.fft.rfftfreq(x.size, 1.0 / fs_hz), spectrum


def plot_speckle_noise(
    noise_m_s: np.ndarray, fs_hz: float, speed_kmh: float, path: str | Path
) -> Path:
    """Write a PNG with the noise in time [mm/s] and its amplitude spectrum; return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t_ms = np.arange(noise_m_s.size) / fs_hz * 1e3
    freq, amp = amplitude_spectrum(noise_m_s, fs_hz)
    fig, (ax_t, ax_f) = plt.subplots(2, 1, figsize=(9, 6.5))
    ax_t.plot(t_ms, noise_m_s * 1e3, lw=0.6, color="#9b2c2c")
    ax_t.set_xlabel("time [ms]")
    ax_t.set_ylabel("speckle noise [mm/s]")
    rms = float(np.sqrt(np.mean(noise_m_s**2)))
    ax_t.set_title(f"simulated speckle noise at {speed_kmh:g} km/h (RMS {rms * 1e3:.3g} mm/s)")
    ax_f.semilogy(freq[1:] / 1e3, amp[1:] * 1e3, lw=0.6, color="#2b6cb0")
    ax_f.set_xlabel("frequency [kHz]")
    ax_f.set_ylabel("amplitude [mm/s]")
    ax_f.set_xlim(0, fs_hz / 2e3)
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return path
