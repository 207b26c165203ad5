"""In-band noise-floor subtraction: an optional last stage of the robust method, before
Step 3 (``SeparationParams.robust_floor_subtraction`` = alpha; 0, the default, is off).

After the despiking and the median of three, what is left of the noise in x1 is a
background spread over the band, while the vibration is concentrated (at low speed
below a few hundred hertz, measured on the track simulator: 95 % of its power below
210 Hz at 2 km/h). Each Fourier coefficient of x1 in [f_L, f_H) is shrunk by the
spectral-subtraction gain (Boll 1979)

    G(f) = max(0, 1 - alpha N / S(f)),   f_L <= f < f_H   (G = 1 elsewhere),

with S(f) the periodogram of x1 averaged over :data:`SMOOTHING_BINS` bins and N the
noise's mean power per bin above f_H, where the paper counts everything as noise: the
median of the periodogram over (f_H, 2 f_H) divided by ln 2 (the median of an
exponential variable is ln 2 times its mean).

N is measured on x1 itself, the signal it shrinks. The despiking low-passes what it
leaves (its running medians and the spline at 1.25 f_H), so x1's level above f_H is
below its in-band level at low speed (appendix-b noise, 2 km/h, -5 dB: 50 times lower
per bin in 2-4 kHz than in 0.25-2 kHz): the subtraction removes less than it could
there. Measuring N on the raw x0 instead (an upper bound: the spikes the despiking
removed are broadband) gained more on the separation benchmark's three noise sources and
lost up to 0.07 of correlation on signals whose spikes are large, narrow and independent
of the background (the bench's and the tests' sleeper-like segments; measured,
docs/separation.md), so it is not the default. alpha = 0.5 is the share chosen on the
tuning seeds (alpha = 1 lowered the noise correlation by up to 0.011 at +5 dB, 20 km/h:
the band near f_H, where the vibration is weak, counted as noise; 0.5 by at most 0.004).
It is off by default: with 0.5 the held-out benchmark gains (mean margin over the oracle
+0.0179 against +0.0154) but one +5 dB cell's noise correlation falls 0.0103 below the
paper's, and on the held-out field-like recording of tests/processing/test_low_snr.py
the UNCERTAIN_VIBRATION flag no longer separates usable sleepers (docs/separation.md).

Where there is no band above f_H to measure (fewer than :data:`MIN_NOISE_BINS` bins
below the Nyquist frequency) x1 is returned as it is. FFTs in numba (Rocket-FFT).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

#: Bins the periodogram is averaged over before the gain (9: the average of 9
#: exponential variables has a relative standard error of 1/3).
SMOOTHING_BINS = 9
#: The band above f_H the noise level is measured in, in units of f_H.
NOISE_BAND = (1.0, 2.0)
#: Fewest periodogram bins in the noise band for a measured level.
MIN_NOISE_BINS = 8


@lru_cache(maxsize=256)
def _bins(n: int, fs_hz: float, f_low_hz: float, f_high_hz: float) -> tuple[int, int, int, int]:
    """(first, end) bins of the noise band and (first, end) bins the gain applies to, of
    an n-sample segment's rfft. The noise band excludes the Nyquist bin (a real
    coefficient: half the degrees of freedom); the gain never touches bin 0 (the mean)."""
    freqs = np.fft.rfftfreq(n, 1.0 / fs_hz)
    lo, hi = NOISE_BAND
    band = np.flatnonzero((freqs > lo * f_high_hz) & (freqs < min(hi * f_high_hz, 0.5 * fs_hz)))
    gain = np.flatnonzero((freqs >= f_low_hz) & (freqs < f_high_hz) & (freqs > 0))
    first, end = (int(band[0]), int(band[-1]) + 1) if band.size else (0, 0)
    g0, g1 = (int(gain[0]), int(gain[-1]) + 1) if gain.size else (0, 0)
    return first, end, g0, g1


def noise_floor(x: np.ndarray, fs_hz: float, f_high_hz: float) -> float:
    """The mean periodogram power per bin of ``x`` (finite) over (f_H, 2 f_H), from its
    median; NaN where fewer than :data:`MIN_NOISE_BINS` bins lie there."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    first, end, _, _ = _bins(x.shape[0], float(fs_hz), 0.0, float(f_high_hz))
    return float(_floor(np.fft.rfft(x), first, end))


@njit(cache=True)
def _floor(spectrum, first, end):
    if end - first < MIN_NOISE_BINS:
        return np.nan
    power = np.empty(end - first)
    for k in range(first, end):
        power[k - first] = spectrum[k].real ** 2 + spectrum[k].imag ** 2
    return np.median(power) / math.log(2.0)


@njit(cache=True)
def periodogram(spectrum):
    """|X_k|^2 of ``spectrum`` (an rfft), bin 0 (the mean) set to 0: it is not a part of
    the noise or of the vibration's spectrum."""
    power = np.empty(spectrum.shape[0])
    for k in range(spectrum.shape[0]):
        power[k] = spectrum[k].real ** 2 + spectrum[k].imag ** 2
    power[0] = 0.0
    return power


@njit(cache=True)
def smoothed_power(spectrum, g0, g1):
    """The :func:`periodogram` of ``spectrum`` at bins g0..g1-1, each averaged over
    SMOOTHING_BINS bins (indices clamped at the ends)."""
    return averaged(periodogram(spectrum), g0, g1)


@njit(cache=True)
def averaged(power, g0, g1):
    """Bins g0..g1-1 of the periodogram ``power``, each averaged over SMOOTHING_BINS bins
    (indices clamped at the ends)."""
    m = power.shape[0]
    half = SMOOTHING_BINS // 2
    out = np.empty(max(g1 - g0, 0))
    for k in range(g0, g1):
        total = 0.0
        for j in range(k - half, k + half + 1):
            total += power[min(max(j, 0), m - 1)]
        out[k - g0] = total / SMOOTHING_BINS
    return out


@njit(cache=True)
def _shrink(spectrum, floor, subtraction, g0, g1):
    """Multiply bins g0..g1-1 of ``spectrum`` in place by max(0, 1 - alpha N / S), S the
    power averaged over SMOOTHING_BINS bins (:func:`smoothed_power`)."""
    smoothed = smoothed_power(spectrum, g0, g1)
    for k in range(g0, g1):
        s = smoothed[k - g0]
        gain = 1.0 - subtraction * floor / s if s > 0 else 0.0
        spectrum[k] *= min(max(gain, 0.0), 1.0)


@njit(cache=True)
def shrink_kernel(x, subtraction, first, end, g0, g1):
    """:func:`subtract_noise_floor` of ``x`` with N measured on ``x`` itself and its bins
    (:func:`bins`) given; numba's FFT is Rocket-FFT's (the same pocketfft as numpy's, bit
    for bit, without numpy's ~12 us of call overhead per transform on this machine: three
    of them were a tenth of a 720-sample segment's separation, measured)."""
    spectrum = np.fft.rfft(x)
    return _shrunk(x, spectrum, _floor(spectrum, first, end), subtraction, g0, g1)


@njit(cache=True)
def _shrunk(x, spectrum, floor, subtraction, g0, g1):
    if not (subtraction > 0 and floor > 0):
        return x.copy()
    _shrink(spectrum, floor, subtraction, g0, g1)
    return np.fft.irfft(spectrum, x.shape[0])


def bins(n: int, fs_hz: float, f_low_hz: float, f_high_hz: float) -> tuple[int, int, int, int]:
    """The bins of :func:`shrink_kernel` for an n-sample segment (cached)."""
    return _bins(int(n), float(fs_hz), float(f_low_hz), float(f_high_hz))


def subtract_noise_floor(x: np.ndarray, fs_hz: float, f_low_hz: float, f_high_hz: float,
                         subtraction: float) -> np.ndarray:
    """``x`` (finite) with its coefficients in [f_L, f_H) shrunk by the gain of the module
    docstring, the noise level N measured on ``x`` itself. Below f_L is the band Step 3
    discards: left as it is. ``x`` (a copy) where the level is not measured or is 0, or
    ``subtraction`` is 0. The mean is kept."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    return shrink_kernel(x, float(subtraction), *bins(x.shape[0], fs_hz, f_low_hz, f_high_hz))
