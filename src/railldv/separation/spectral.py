"""In-band noise-floor subtraction: an optional last stage of the default method, before
Step 3 (``SeparationParams.robust_floor_subtraction`` = alpha; 0, the default, is off).

After the despiking and the median of three, what is left of the noise in x1 is a
background spread over the whole spectrum, while the vibration is concentrated (at low
speed below a few hundred hertz, measured on the track simulator: 95 % of its power
below 210 Hz at 2 km/h). Above f_H the paper counts everything as noise (xi2), so the
power there measures the background's level. Assuming that level continues below f_H
(a white or slowly varying background), each in-band Fourier coefficient of x1 is
shrunk by the spectral-subtraction gain

    G(f) = max(0, 1 - alpha N / S(f)),   f_L <= f < f_H   (G = 1 elsewhere),

with S(f) the periodogram of x1 averaged over :data:`SMOOTHING_BINS` bins, N the
background's mean power per bin (the median of the periodogram over (f_H, 2 f_H) divided
by ln 2: the median of an exponential variable is ln 2 times its mean) and alpha
``subtraction`` (Boll 1979; alpha = 1 is the power-subtraction Wiener gain). alpha
below 1 shrinks less where the vibration is weak: on the tuning seeds alpha = 1 lowered
the noise correlation by up to 0.011 at +5 dB, 20 km/h (a part of the vibration near f_H
counted as noise), 0.5 by at most 0.004. With 0.5 the held-out vibration correlation
rises in most cells (by up to 0.02 at 2-4 km/h, -5 dB) but the noise correlation of one
+5 dB cell falls 0.0103 below the paper's method, outside the 0.01 the benchmark allows,
and the field recordings' levels were not measured with it: so it is not on by default
(docs/separation.md).

The background's level is not known where there is no band above f_H to measure it
(fewer than :data:`MIN_NOISE_BINS` bins below the Nyquist frequency): x1 is returned as
it is. Numpy's FFT: O(N log N), a few per cent of a segment's separation.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import uniform_filter1d

#: Bins the periodogram is averaged over before the gain (9: the average of 9
#: exponential variables has a relative standard error of 1/3).
SMOOTHING_BINS = 9
#: The band above f_H the background is measured in, in units of f_H.
NOISE_BAND = (1.0, 2.0)
#: Fewest periodogram bins in the noise band for a measured background.
MIN_NOISE_BINS = 8


def noise_floor(x: np.ndarray, fs_hz: float, f_high_hz: float) -> float:
    """The mean periodogram power per bin of ``x`` (mean removed) over (f_H, 2 f_H), from
    its median; NaN where fewer than :data:`MIN_NOISE_BINS` bins lie there."""
    power = _periodogram(np.asarray(x, dtype=np.float64) - np.mean(x))
    freqs = np.fft.rfftfreq(np.shape(x)[0], 1.0 / fs_hz)
    return _floor(power, freqs, fs_hz, f_high_hz)


def _periodogram(x: np.ndarray) -> np.ndarray:
    spectrum = np.fft.rfft(x)
    return spectrum.real**2 + spectrum.imag**2


def _floor(power: np.ndarray, freqs: np.ndarray, fs_hz: float, f_high_hz: float) -> float:
    lo, hi = NOISE_BAND
    # the Nyquist bin is excluded: a real coefficient, half the degrees of freedom
    band = (freqs > lo * f_high_hz) & (freqs < min(hi * f_high_hz, 0.5 * fs_hz))
    if np.count_nonzero(band) < MIN_NOISE_BINS:
        return math.nan
    return float(np.median(power[band])) / math.log(2.0)


def subtract_noise_floor(x: np.ndarray, fs_hz: float, f_low_hz: float, f_high_hz: float,
                         subtraction: float) -> np.ndarray:
    """``x`` (finite) with its coefficients in [f_L, f_H) shrunk by the gain of the module
    docstring (below f_L is the band Step 3 discards: left as it is); ``x`` itself (a
    copy) where the floor is not measured, 0 or ``subtraction`` is 0. The mean is kept."""
    x = np.asarray(x, dtype=np.float64)
    if not subtraction > 0:
        return x.copy()
    mean = float(np.mean(x))
    spectrum = np.fft.rfft(x - mean)
    power = spectrum.real**2 + spectrum.imag**2
    freqs = np.fft.rfftfreq(x.shape[0], 1.0 / fs_hz)
    floor = _floor(power, freqs, fs_hz, f_high_hz)
    if not floor > 0:
        return x.copy()
    smoothed = uniform_filter1d(power, SMOOTHING_BINS, mode="nearest")
    gain = 1.0 - subtraction * floor / np.maximum(smoothed, np.finfo(np.float64).tiny)
    np.clip(gain, 0.0, 1.0, out=gain)
    gain[(freqs >= f_high_hz) | (freqs < f_low_hz)] = 1.0
    return np.fft.irfft(gain * spectrum, x.shape[0]) + mean
