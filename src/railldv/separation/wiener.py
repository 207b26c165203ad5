"""Empirical Wiener filter with a running-median pilot: the robust method's last stage
(``SeparationParams.robust_wiener_passes``; 0 turns it off).

After the despiking and the votes, what is left of the noise in x1 is a background the
votes could not outvote: at low speed the speckle noise is slow and dense, and the
despiked x1 and the paper's x1 both keep it, so the median of three follows them
(appendix-b noise, 2 km/h, -5 dB: a running median of 101 samples alone scores 0.908
where the median of three scores 0.859). Which of x1's frequencies are vibration is
judged by a pilot estimate of the vibration, the running median of x0 (dropouts filled)
over the vote's adapted window, as the empirical Wiener filter of Ghael, Sayeed &
Baraniuk (1997) judges them by a pilot denoised signal: each Fourier coefficient of x1
(after the optional noise-floor subtraction, if it is on) in [f_L, f_H) is multiplied by

    G(f) = S_p(f) / (S_p(f) + S_r(f)),

S_p the pilot's periodogram and S_r that of x1 - pilot (what the pilot calls noise),
each averaged over :data:`~railldv.separation.spectral.SMOOTHING_BINS` bins
(:func:`~railldv.separation.spectral.smoothed_power`; bin 0, the mean, counted as 0 and
never changed). It is the Wiener gain with the pilot as the
signal and its residual as the noise: no share to choose.

Passes. The vote's window is adapted on the band-limited fit of the despiked x1, which
still holds the in-band background, so at low speed it stays shorter than the vibration
allows. Each further pass adapts the pilot's window again (the same rule,
:func:`~railldv.separation.robust._adapted_window`, over :func:`pilot_windows`: the
vote's candidates, then 3 and 4 periods of f_H) on the low-pass of the last output, and
filters x1 again with the new pilot (every pass filters x1, so the output depends on the
window alone); the passes stop when the window repeats (the output would too). On the
tuning seeds (docs/separation.md) one pass gave +0.016 over the paper's method at
2 km/h, -5 dB (appendix-b noise), six +0.030 (held out: +0.036).

The filter runs only where the vote's window grew past its first, half a period of f_H
(:func:`applies`). Where the window stayed there, the fit has content near f_H (high
speed), the median of five (or of three, with dense spikes) votes at half a period, and
the pilot's running median would cut that content. It is off by default: it costs
15-30 % of the separation's throughput, and it loses 0.003-0.008 of correlation on signals
with modes near f_H. It also lowers the separated RMS towards the in-band truth, which
is away from the full-band truth that the quality flag's test is judged by
(docs/separation.md).

What the gain removes goes into xi2 (:func:`~railldv.separation.filters.step3_kernel`),
so x0 = x2 + xi holds as without it (up to the band below f_L, which Step 3 drops).

Numba caches :func:`wiener_kernel` keyed on this file alone, not on the kernels it calls
from :mod:`~railldv.separation.robust` and :mod:`~railldv.separation.filters` (see
:mod:`~railldv.separation._fused`): change this file with any change to them, or clear
the cache. FFTs in numba (Rocket-FFT, as :mod:`~railldv.separation.spectral`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from railldv.separation.filters import sosfiltfilt_odd
from railldv.separation.robust import (
    WINDOW_LOSS,
    _adapted_window,
    candidate_windows,
    running_median,
)
from railldv.separation.spectral import smoothed_power

#: The pilot's running-median lengths beyond the vote's candidates
#: (:func:`~railldv.separation.robust.candidate_windows`), in periods of f_H.
LONGER_PILOT_PERIODS = (3.0, 4.0)


def pilot_windows(fs_hz: float, f_high_hz: float) -> np.ndarray:
    """Odd running-median lengths the pilot may take, shortest first: the vote's
    candidates, then 3 and 4 periods of f_H (25, 37, 51, 77, 101, 151, 201 samples at
    2 kHz, 100 kHz)."""
    period = fs_hz / f_high_hz
    longer = [2 * max(1, round(period * m / 2.0)) + 1 for m in LONGER_PILOT_PERIODS]
    return np.concatenate((candidate_windows(fs_hz, f_high_hz),
                           np.array(longer, dtype=np.int64)))


@njit(cache=True)
def applies(window, windows):
    """Whether the filter runs after a vote that took ``window`` of ``windows``: only
    where the vote's window grew past its first, half a period of f_H (module
    docstring)."""
    return window > windows[0]


@njit(cache=True)
def pilot_filtered(spectrum, pilot, g0, g1):
    """irfft of ``spectrum`` (a segment's rfft) with bins g0..g1-1 multiplied by the gain
    S_p / (S_p + S_r) of the module docstring for this ``pilot`` (a bin where both are 0
    is kept)."""
    pilot_spectrum = np.fft.rfft(pilot)
    signal_power = smoothed_power(pilot_spectrum, g0, g1)
    noise_power = smoothed_power(spectrum - pilot_spectrum, g0, g1)
    out = spectrum.copy()
    for k in range(g0, g1):
        total = signal_power[k - g0] + noise_power[k - g0]
        if total > 0:
            out[k] *= signal_power[k - g0] / total
    return np.fft.irfft(out, pilot.shape[0])


@njit(cache=True)
def wiener_kernel(x, filled, window, windows, low, low_zi, pad, passes, g0, g1):
    """``x`` (x1 after the votes and the optional subtraction, finite) after up to
    ``passes`` passes of the module docstring: the
    pilot is the running median of ``filled`` (x0, dropouts filled) over ``window``
    samples, then over the window adapted from ``windows`` on the low-pass (``low``,
    Step 3's) of the last output. ``x`` (a copy) with ``passes`` < 1."""
    spectrum = np.fft.rfft(x)
    out = x.copy()
    for p in range(passes):
        out = pilot_filtered(spectrum, running_median(filled, window), g0, g1)
        if p + 1 == passes:
            break
        adapted = _adapted_window(sosfiltfilt_odd(low, low_zi, out, pad), windows, WINDOW_LOSS)
        if adapted == window:
            break
        window = adapted
    return out
