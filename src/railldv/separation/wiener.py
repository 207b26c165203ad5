"""Empirical Wiener filter with a running-median pilot: the robust method's last stage
(``SeparationParams.robust_wiener_passes``, 6 by default; 0 turns it off).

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
never changed). It is the Wiener gain with the pilot as the signal and its residual as
the noise: no share to choose.

Passes. The vote's window is adapted on the band-limited fit of the despiked x1, which
still holds the in-band background, so at low speed it stays shorter than the vibration
allows. Each further pass adapts the pilot's window again (the same rule,
:func:`~railldv.separation.robust._adapted_window`, over :func:`pilot_windows`: the
vote's candidates, then 3 and 4 periods of f_H) on the low-pass of the last output, and
filters x1 again with the new pilot (every pass filters x1, so the output depends on the
window alone); the passes stop when the window repeats (the output would too). On the
tuning seeds (docs/separation.md) one pass gave +0.016 over the paper's method at
2 km/h, -5 dB (appendix-b noise), six +0.030 (held out: +0.035).

Lines. Where x1's periodogram has a narrow peak, a track or sleeper mode, the pilot's
running median may cut it and the gain would count it as noise. So a bin whose 9-bin
average exceeds :data:`LINE_RATIO` times the local background (:func:`spectral_lines`)
keeps its coefficient. On sleeper-like segments of 7 200 samples with modes at 720 and
1 400 Hz, this brings the loss against the default from 0.008 to 0.002.

The filter runs only where the vote's window grew past its first, half a period of f_H
(:func:`applies`). Where the window stayed there, the fit has content near f_H (high
speed), the median of five (or of three, with dense spikes) votes at half a period, and
the pilot's running median would cut that content. On by default (since 0.2.0): on 12
held-out seeds it meets every target of the benchmark (docs/separation.md) and it
lowers the separated RMS towards the in-band truth (by 1.2-2.1 dB on the ballasted
synthetic recording). It costs about 10 % of the throughput, and it loses 0.002-0.003 of
correlation on signals with modes near f_H that the periodogram cannot resolve.

What the gain removes goes into xi2 (:func:`~railldv.separation.filters.step3_kernel`),
so x0 = x2 + xi holds as without it (up to the band below f_L, which Step 3 drops).

Its numba cache is keyed on every railldv kernel module (:mod:`railldv._kernel_cache`),
so a change to the kernels it calls from :mod:`~railldv.separation.robust` and
:mod:`~railldv.separation.filters` rebuilds it. FFTs in numba (Rocket-FFT, as
:mod:`~railldv.separation.spectral`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from railldv.separation._sorted_window import running_median
from railldv.separation.filters import sosfiltfilt_odd
from railldv.separation.robust import WINDOW_LOSS, _adapted_window, candidate_windows
from railldv.separation.spectral import averaged, periodogram, smoothed_power

#: A bin is a spectral line, kept as it is, where x1's periodogram averaged over 9 bins
#: exceeds this many times the local background: the median of the periodogram over
#: +-LINE_HALF_WIDTH bins, divided by ln 2 (the mean of an exponential variable; chosen on
#: the tuning seeds, docs/separation.md).
LINE_RATIO = 3.0
LINE_HALF_WIDTH = 32
#: The pilot's running-median lengths beyond the vote's candidates
#: (:func:`~railldv.separation.robust.candidate_windows`), in periods of f_H.
LONGER_PILOT_PERIODS = (3.0, 4.0)


def pilot_windows(fs_hz: float, f_high_hz: float) -> np.ndarray:
    """Odd running-median lengths the pilot may take, shortest first: the vote's
    candidates, then 3 and 4 periods of f_H (25, 37, 51, 77, 101, 151, 201 samples at
    2 kHz, 100 kHz)."""
    return candidate_windows(fs_hz, f_high_hz, LONGER_PILOT_PERIODS)


@njit(cache=True)
def applies(window, windows):
    """Whether the filter runs after a vote that took ``window`` of ``windows``: only
    where the vote's window grew past its first, half a period of f_H (module
    docstring)."""
    return window > windows[0]


@njit(cache=True)
def spectral_lines(spectrum, g0, g1):
    """Which of bins g0..g1-1 of ``spectrum`` (an rfft) are lines: the 9-bin average of
    the periodogram above LINE_RATIO times the median over +-LINE_HALF_WIDTH bins / ln 2.
    The median's indices are clamped to bins 1..m-1: the mean's bin 0 (counted 0) would
    pull the background of the lowest bins down and call them lines. The medians are one
    running median over the bins needed (O(K w), not a sort per bin)."""
    if g1 <= g0:
        return np.zeros(0, dtype=np.bool_)
    power = periodogram(spectrum)
    m = power.shape[0]
    h = LINE_HALF_WIDTH
    clamped = np.empty(g1 - g0 + 2 * h)  # bins g0 - h .. g1 - 1 + h, clamped
    for j in range(clamped.shape[0]):
        clamped[j] = power[min(max(g0 - h + j, 1), m - 1)]
    background = running_median(clamped, 2 * h + 1)[h:h + g1 - g0]
    return averaged(power, g0, g1) > LINE_RATIO * (background / math.log(2.0))


@njit(cache=True)
def pilot_filtered(spectrum, pilot, g0, g1, lines):
    """irfft of ``spectrum`` (a segment's rfft) with bins g0..g1-1 multiplied by the gain
    S_p / (S_p + S_r) of the module docstring for this ``pilot``, except where ``lines``
    (over g0..g1-1; a bin where S_p and S_r are both 0 is kept too)."""
    pilot_spectrum = np.fft.rfft(pilot)
    signal_power = smoothed_power(pilot_spectrum, g0, g1)
    noise_power = smoothed_power(spectrum - pilot_spectrum, g0, g1)
    out = spectrum.copy()
    for k in range(g0, g1):
        total = signal_power[k - g0] + noise_power[k - g0]
        if total > 0 and not lines[k - g0]:
            out[k] *= signal_power[k - g0] / total
    return np.fft.irfft(out, pilot.shape[0])


@njit(cache=True)
def wiener_kernel(x, filled, first_pilot, window, windows, low, low_zi, pad, passes, g0, g1):
    """(filtered, its low-pass) of ``x`` (x1 after the votes and the optional
    subtraction, finite) after up to ``passes`` passes of the module docstring: the pilot
    is ``first_pilot``, the running median of ``filled`` (x0, dropouts filled) over
    ``window`` samples (the vote's long median, computed once), then the running median
    of ``filled`` over the window adapted from ``windows`` on the low-pass (``low``,
    Step 3's) of the last output. The low-pass is that of the output where the passes
    stopped on a repeated window (Step 3 reuses it), an empty array where they ran out.
    ``x`` (a copy) with ``passes`` < 1."""
    spectrum = np.fft.rfft(x)
    lines = spectral_lines(spectrum, g0, g1)
    out = x.copy()
    low_out = np.empty(0)
    pilot = first_pilot
    for p in range(passes):
        out = pilot_filtered(spectrum, pilot, g0, g1, lines)
        low_out = np.empty(0)
        if p + 1 == passes:
            break
        low_out = sosfiltfilt_odd(low, low_zi, out, pad)
        adapted = _adapted_window(low_out, windows, WINDOW_LOSS)
        if adapted == window:
            break
        window = adapted
        pilot = running_median(filled, window)
    return out, low_out
