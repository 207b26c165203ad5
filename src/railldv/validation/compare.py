"""Spectra and agreement measures between a measured and a simulated signal.

Definitions (used by validation and calibration alike):

- **amplitude spectral density** (ASD) of a segment: mean removed, Hann window w,
  ``|X(f)| sqrt(2 / (fs sum w^2))`` [units / sqrt(Hz)], zero-padded to a common FFT
  length so segments of different lengths share one frequency grid; for broadband
  noise its level does not depend on the segment length;
- **band levels**: the band is cut into log-spaced bands (``bands_per_octave``, 3 by
  default: third octaves); a band's level is the RMS of the ASD over the FFT bins in
  it, the mean over segments taken on the power (ASD squared);
- **RMS ratio** = RMS(measured) / RMS(simulated) over the same wheel-position window;
- **spectral log deviation** = mean over bands of |ln(B_meas / B_sim)| (0 for equal
  spectra; 0.1 is about 10 % per band), and its signed **log bias** (mean of the
  ln-ratios: > 0 where the measurement is larger);
- **log-spectrum correlation**: Pearson correlation of ln B_meas and ln B_sim over the
  bands (shape agreement, blind to a constant factor);
- **spectral centroid**: the power-weighted mean band centre frequency (sqrt of the
  edges' product); the ratio measured / simulated > 1 means the measurement has more
  energy at higher frequencies (a stiffer track, for instance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import fft as sp_fft

from railldv.errors import InvalidParameterError
from railldv.metrics import nan_rms


def fft_length(n_samples: int) -> int:
    """A fast FFT length of at least ``n_samples``."""
    return int(sp_fft.next_fast_len(max(int(n_samples), 2)))


def asd(x: np.ndarray, fs_hz: float, n_fft: int) -> tuple[np.ndarray, np.ndarray]:
    """(frequency [Hz], amplitude spectral density) of one segment (module docstring)."""
    x = np.asarray(x, float)
    finite = np.isfinite(x)
    x = np.where(finite, x - np.mean(x[finite]) if finite.any() else 0.0, 0.0)
    w = np.hanning(x.size) if x.size > 2 else np.ones(x.size)
    spec = np.abs(sp_fft.rfft(x * w, n=n_fft)) * math.sqrt(2.0 / (fs_hz * np.sum(w**2)))
    return sp_fft.rfftfreq(n_fft, 1.0 / fs_hz), spec


def mean_power_asd(segments: list[np.ndarray], fs_hz: float,
                   n_fft: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """ASD of a set of segments: sqrt of the mean of their squared ASDs on one grid."""
    if not segments:
        raise InvalidParameterError("no segments to average")
    n_fft = n_fft or fft_length(max(s.size for s in segments))
    freqs, power = None, 0.0
    for seg in segments:
        freqs, spec = asd(seg, fs_hz, n_fft)
        power = power + spec**2
    return freqs, np.sqrt(power / len(segments))


def band_edges(band_hz: tuple[float, float], bands_per_octave: int = 3) -> np.ndarray:
    """Log-spaced band edges from ``band_hz[0]`` to ``band_hz[1]`` [Hz]."""
    lo, hi = float(band_hz[0]), float(band_hz[1])
    if not (0 < lo < hi and math.isfinite(hi)):
        raise InvalidParameterError(f"band must satisfy 0 < low < high, got {band_hz}")
    n = max(1, math.ceil(bands_per_octave * math.log2(hi / lo)))
    return np.geomspace(lo, hi, n + 1)


def band_levels(freqs: np.ndarray, spectrum: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """RMS of ``spectrum`` over the bins inside each band; NaN for a band with no bin."""
    out = np.full(edges.size - 1, np.nan)
    for b in range(edges.size - 1):
        inside = (freqs >= edges[b]) & (freqs < edges[b + 1])
        if inside.any():
            out[b] = nan_rms(spectrum[inside])
    return out


@dataclass(frozen=True)
class SpectralAgreement:
    """Agreement of measured and simulated band levels (module docstring)."""

    log_deviation: float
    log_bias: float
    log_correlation: float
    centroid_measured_hz: float
    centroid_simulated_hz: float

    @property
    def centroid_ratio(self) -> float:
        return self.centroid_measured_hz / self.centroid_simulated_hz


def centroid_hz(levels: np.ndarray, edges: np.ndarray) -> float:
    """Power-weighted mean of the band centres [Hz]."""
    centres = np.sqrt(edges[:-1] * edges[1:])
    ok = np.isfinite(levels)
    power = levels[ok] ** 2
    return float(np.sum(power * centres[ok]) / np.sum(power)) if power.sum() > 0 else math.nan


def spectral_agreement(measured: np.ndarray, simulated: np.ndarray,
                       edges: np.ndarray) -> SpectralAgreement:
    """Compare two sets of band levels on the same ``edges``."""
    ok = np.isfinite(measured) & np.isfinite(simulated) & (measured > 0) & (simulated > 0)
    if ok.sum() < 1:
        raise InvalidParameterError("no band with a finite, positive level on both sides")
    ratio = np.log(measured[ok] / simulated[ok])
    corr = (float(np.corrcoef(np.log(measured[ok]), np.log(simulated[ok]))[0, 1])
            if ok.sum() >= 3 else math.nan)
    return SpectralAgreement(float(np.mean(np.abs(ratio))), float(np.mean(ratio)), corr,
                             centroid_hz(measured, edges), centroid_hz(simulated, edges))


def relative_deviation(measured: float, simulated: float) -> float:
    """(measured - simulated) / simulated."""
    return (measured - simulated) / simulated if simulated != 0 else math.nan
