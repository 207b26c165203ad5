"""Per-sleeper spectrum of the imputed signal x1 and its dominant frequency (Fig. 9c-d).

Estimator
---------
For each of a sleeper's segments the imputed signal x1 (after Steps 1-2) is
detrended (least-squares line: removes the offset and slow drift that would
leak through the window), multiplied by a Hann window and Fourier transformed
on a fixed grid of ``m`` frequencies over ``[0, f_max]`` (``f_max = 2 f_H``) by
the chirp-z / zoom FFT (:class:`scipy.signal.ZoomFFT`; the segment is zero-padded
to a multiple of 512 samples first, which leaves the DTFT unchanged and lets
sleepers share transforms). The amplitude is ``2 |X(f)| / sum(window)`` (a
sinusoid of amplitude A gives a peak of A). The sleeper's spectrum is the
weighted mean of the segments' *power* spectra with the segment weights of the
metrics (Gaussian, or the centre segment alone), returned as an amplitude.

The dominant frequency is the highest local maximum of that spectrum inside
``[f_L, f_H]`` (an interior grid point larger than both neighbours), refined by
a parabola through the log-power at the maximum and its two neighbours (exact
for a Gaussian-shaped peak, and within a small fraction of the grid step for
the Hann main lobe, which is ``4 / T`` wide for a segment of ``T = d / v``
seconds). NaN when the band holds no local maximum (e.g. a spectrum falling
monotonically from f_L). The frequency *resolution* remains ``~1 / T``: two
modes closer than that are one peak.
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache

import numpy as np
from scipy.signal import ZoomFFT

#: Segments are zero-padded to a multiple of this length before the zoom FFT.
PAD_QUANTUM = 512


def spectrum_frequencies(f_max_hz: float, points: int) -> np.ndarray:
    """The spectrum grid: ``points`` frequencies from 0 to ``f_max_hz`` inclusive [Hz]."""
    return np.linspace(0.0, float(f_max_hz), int(points))


@lru_cache(maxsize=64)
def _zoom(n_padded: int, f_max_hz: float, points: int, fs_hz: float) -> ZoomFFT:
    return ZoomFFT(n_padded, [0.0, f_max_hz], m=points, fs=fs_hz, endpoint=True)


@lru_cache(maxsize=256)
def _window(n: int) -> np.ndarray:
    w = periodic_hann(n) if n > 1 else np.ones(1)
    w.setflags(write=False)
    return w


def periodic_hann(n: int) -> np.ndarray:
    """``scipy.signal.windows.hann(n, sym=False)``, to the bit, at half its cost.

    scipy sums ``0.5 cos(0 x) + 0.5 cos(x)`` over ``x = linspace(-pi, pi, n + 1)`` and
    drops the last point; the first term is exactly 0.5, so one cosine gives the same
    bits. Segments of a sleeper at a new speed have a new length: the window is rarely
    reused, and scipy's took a third of the spectrum's time.
    """
    fac = np.linspace(-np.pi, np.pi, n + 1)[:-1]
    return 0.5 + 0.5 * np.cos(fac)


def _detrend(x: np.ndarray) -> np.ndarray:
    n = x.shape[-1]
    t = np.arange(n, dtype=float) - (n - 1) / 2.0
    denom = float(np.sum(t * t))
    # Plain reductions, not BLAS dot: per-call thread start-up dominates at these sizes.
    slope = (x * t).sum(axis=-1) / denom if denom > 0 else np.zeros(x.shape[:-1])
    return x - x.mean(axis=-1)[..., None] - slope[..., None] * t


def segment_power(segments: np.ndarray, fs_hz: float, f_max_hz: float,
                  points: int) -> np.ndarray:
    """Amplitude-normalised power ``(2 |X| / sum w)^2`` of each row on the grid [(m/s)^2]."""
    x = np.atleast_2d(np.asarray(segments, float))
    n = x.shape[-1]
    w = _window(n)
    xw = _detrend(x) * w
    n_pad = PAD_QUANTUM * math.ceil(n / PAD_QUANTUM)
    if n_pad > n:
        xw = np.concatenate([xw, np.zeros((x.shape[0], n_pad - n))], axis=1)
    spectrum = _zoom(n_pad, float(f_max_hz), int(points), float(fs_hz))(xw, axis=-1)
    return (2.0 * np.abs(spectrum) / w.sum()) ** 2


def weighted_amplitude(power: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Amplitude of the weighted mean power spectrum (rows of ``power``, weights renormalised)."""
    w = np.asarray(weights, float)
    total = w.sum()
    if power.shape[0] == 0 or not total > 0:
        return np.full(power.shape[-1], np.nan)
    return np.sqrt((w[:, None] * power).sum(axis=0) / total)


def dominant_frequency(freq_hz: np.ndarray, amplitude: np.ndarray, f_low_hz: float,
                       f_high_hz: float) -> float:
    """Highest local maximum of ``amplitude`` in ``[f_low, f_high]``, parabola-refined [Hz]."""
    amp = np.asarray(amplitude, float)
    f = np.asarray(freq_hz, float)
    if not np.all(np.isfinite(amp)) or amp.size < 3:
        return math.nan
    inner = np.arange(1, amp.size - 1)
    inner = inner[(f[inner] >= f_low_hz) & (f[inner] <= f_high_hz)]
    peaks = inner[(amp[inner] > amp[inner - 1]) & (amp[inner] >= amp[inner + 1])]
    if peaks.size == 0:
        return math.nan
    i = int(peaks[np.argmax(amp[peaks])])
    with np.errstate(divide="ignore"):
        y0, y1, y2 = np.log(amp[i - 1: i + 2] ** 2)
    curvature = y0 - 2.0 * y1 + y2
    shift = 0.5 * (y0 - y2) / curvature if np.isfinite(curvature) and curvature < 0 else 0.0
    step = f[1] - f[0]
    return float(np.clip(f[i] + np.clip(shift, -0.5, 0.5) * step, f_low_hz, f_high_hz))


#: The spectral features of each sleeper: this many log-spaced bands over [f_L, f_H].
FEATURE_BANDS = 4


def feature_band_edges_hz(f_low_hz: float, f_high_hz: float,
                          n_bands: int = FEATURE_BANDS) -> np.ndarray:
    """``n_bands + 1`` log-spaced edges over [f_L, f_H] (from f_H / 16 for a low-pass) [Hz]."""
    lo = f_low_hz if f_low_hz > 0 else f_high_hz / 16.0
    return np.geomspace(lo, f_high_hz, n_bands + 1)


def spectral_features(freq_hz: np.ndarray, amplitude: np.ndarray,
                      edges_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Band levels and spectral centroid of each row of ``amplitude`` (on ``freq_hz``).

    Returns the band levels, in dB re 1 (m/s)^2 of the mean power in each band, shape
    (n, n_bands), and the centroid sum f P / sum P from the first to the last edge, in Hz,
    shape (n,). NaN where a row has no finite power in the band.
    """
    f = np.asarray(freq_hz, float)
    power = np.asarray(amplitude, float) ** 2
    power = np.atleast_2d(power)
    levels = np.full((power.shape[0], len(edges_hz) - 1), np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        for b, (lo, hi) in enumerate(itertools.pairwise(edges_hz)):
            inside = (f >= lo) & (f < hi) if b < len(edges_hz) - 2 else (f >= lo) & (f <= hi)
            if inside.any():
                mean = power[:, inside].mean(axis=1)
                levels[:, b] = np.where(mean > 0, 10.0 * np.log10(mean), np.nan)
        band = (f >= edges_hz[0]) & (f <= edges_hz[-1])
        total = power[:, band].sum(axis=1)
        centroid = (power[:, band] * f[band]).sum(axis=1) / total
    centroid = np.where(total > 0, centroid, np.nan)
    return levels, centroid
