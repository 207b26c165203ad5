"""The default separation: the paper's Steps 1-2, spike-mixture smoothing, a median of
three.

Model: x0 = x + e with the vibration x band-limited to [0, f_H] and the noise e
heavy-tailed (a background plus spikes of any width). Starting from the paper's
Steps 1-2 (Haar labels of P % of the samples, ARIMA imputation, x1), every sample is
judged by a robust state-space smoother (:mod:`~railldv.separation.smoother`): the
level of an integrated random walk (a cubic smoothing spline, half-power point at
1.25 f_H) observed as each sample with probability 1 - p under small Gaussian noise
N(0, s0^2) and with probability p as an outlier N(0, s1^2); p, s0 and s1 are estimated by
EM from the segment (``iterations`` passes, from the low-pass of the running median of
x1 over half a period of f_H and the share of its residuals beyond ``threshold``
scaled MADs). A sample whose posterior outlier probability exceeds 0.15 takes the
smoothed level; the others keep x0 exactly. The paper's share P % is fixed; here the
share adapts: spikes wider than a Haar pair, which Step 1 misses at low speed, are
rejected, and samples Step 1 labelled although they fit are given back. (Until
0.2.0 this stage was a hard-rejection refinement, x1 = x0 within 3 scaled MADs of a
band-limited fit and the fit elsewhere, 8 passes; the smoother replaced it, measured in
docs/separation.md.)

Median of three. The despiked x1 is then replaced, per measured sample, by the median of
three estimates of it: the despiked x1, the paper's Step 2 x1 and a running median of x0
(dropouts filled by the despiked x1, which alone bridges them) whose length adapts to the
segment (:func:`_adapted_window`). Each of the three fails on a different noise (the
despiking on dense near-Gaussian noise, the paper's fixed P % on spikes wider than a
Haar pair, the running median on dense narrow spikes), and the median follows the two
that agree; a median of three lies between any two of them. At high speed (the adapted
window stayed at half a period) and where the smoother replaced at most
:data:`FIVE_VOTE_SHARE` of the measured samples, a running median of x0 over 15 samples
(:func:`five_vote_window`) and a Hampel identifier of x0 (+-3 samples) vote too, a
median of five: the oracle's best window there is 5-15 samples (measured,
docs/separation.md); dense spikes (a larger share) keep the median of three, which a
short window would follow.

Gate. The despiking (and that median of three) only runs when the first residual is
heavy-tailed, excess kurtosis above ``min_kurtosis`` (a Gaussian residual has 0): on
dense, near-Gaussian noise rejecting its tails loses more vibration than noise
(measured, docs/separation.md). There short windows vote instead: x1 is the per-sample
median of the paper's x1, a running median of x0 over a tenth of a period of f_H and a
Hampel identifier of x0 (+-1/16 of a period, 3 scaled MADs): 5 and +-3 samples at 2 kHz,
100 kHz. (Chosen on the tuning seeds, where only scatterer noise at 12-20 km/h closes
the gate: margin over the oracle -0.009 to +0.012 at 20 km/h, -0.009 to -0.000 at 12.)

NaN samples (dropouts) are never kept: they take the smoothed level.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from railldv.separation._sorted_window import hampel, running_median
from railldv.separation.filters import butterworth, pad_length, sosfiltfilt_odd
from railldv.separation.smoother import CUTOFF_RATIO, despiked, spline_lambda

#: Residuals below this (the segment is scaled to max |x0| = 1) are round-off: nothing to
#: refine (a constant segment's low-pass differs from it by a few ulp).
_ROUNDOFF = 1e-12


def excess_kurtosis(r: np.ndarray) -> float:
    """Sample excess kurtosis m4 / m2^2 - 3 of ``r`` (0 for a Gaussian; NaN if constant)."""
    return float(_excess_kurtosis(np.ascontiguousarray(r, dtype=np.float64)))


@njit(cache=True)
def _excess_kurtosis(r):
    n = r.shape[0]
    mean = 0.0
    for i in range(n):
        mean += r[i]
    mean /= n
    m2 = 0.0
    m4 = 0.0
    for i in range(n):
        c = (r[i] - mean) ** 2
        m2 += c
        m4 += c * c
    m2 /= n
    m4 /= n
    return m4 / (m2 * m2) - 3.0 if m2 > 0 else np.nan


def median_window(fs_hz: float, f_high_hz: float) -> int:
    """Odd running-median length spanning half a period of f_H (25 samples: 2 kHz, 100 kHz)."""
    return 2 * max(1, round(fs_hz / (4.0 * f_high_hz))) + 1


#: The median of three's running-median candidates, in periods of f_H: half a period
#: (the refinement's start), then longer ones tried in turn (25, 37, 51, 77, 101 samples
#: at 2 kHz, 100 kHz).
_CANDIDATE_PERIODS = (0.5, 0.7, 1.0, 1.5, 2.0)
#: A longer candidate is taken while the running median of the band-limited fit changes
#: the fit by less than this share of its variance (chosen on the tuning seeds: worst
#: -5 dB margin -0.007 for shares 0.01-0.03, -0.011 with the half period alone).
WINDOW_LOSS = 0.02


def candidate_windows(fs_hz: float, f_high_hz: float, more_periods=()) -> np.ndarray:
    """Odd running-median lengths the median of three may take, shortest first: the first
    is :func:`median_window`; the others span 0.7, 1, 1.5 and 2 periods of f_H (37, 51, 77
    and 101 samples at 2 kHz, 100 kHz), then ``more_periods`` (the Wiener filter's pilot)."""
    period = fs_hz / f_high_hz
    longer = [2 * max(1, round(period * m / 2.0)) + 1
              for m in (*_CANDIDATE_PERIODS[1:], *more_periods)]
    return np.array([median_window(fs_hz, f_high_hz), *longer], dtype=np.int64)


def short_windows(fs_hz: float, f_high_hz: float) -> tuple[int, int]:
    """(running-median length, Hampel half-window) of the light-tailed vote: a tenth and
    +-1/16 of a period of f_H (5 and 3 samples at 2 kHz, 100 kHz)."""
    return (2 * max(1, round(fs_hz / (20.0 * f_high_hz))) + 1,
            max(1, round(fs_hz / (16.0 * f_high_hz))))


@njit(cache=True)
def _residual(x0, s, finite):
    r = np.zeros(x0.shape[0])
    for i in range(x0.shape[0]):
        if finite[i]:
            r[i] = x0[i] - s[i]
    return r


@njit(cache=True)
def _refine_kernel(x0, x1, sos, zi, padlen, threshold, iterations, min_kurtosis, windows,
                   short_window, hampel_half_window, spline_lam):
    """(new x1, kept, ran, window, long median): the despiking and median of three of
    :func:`refine`; ``window`` is the adapted running-median length and the long median
    the running median of x0 (dropouts filled) over it, the Wiener filter's first pilot
    (0 and an empty array where the despiking did not run: the light-tailed vote or
    nothing to refine)."""
    n = x0.shape[0]
    finite = ~np.isnan(x0)
    kept = finite.copy()
    s = sosfiltfilt_odd(sos, zi, x1, padlen)
    r = _residual(x0, s, finite)
    if iterations < 1 or not np.max(np.abs(r)) > _ROUNDOFF:
        return x1, kept, False, 0, np.empty(0)
    if not _excess_kurtosis(r[finite]) > min_kurtosis:  # light tails: short windows vote
        x0f = _interpolated(x0, finite)  # dropouts vote too: bridged linearly
        vote = _median_of_three(x1, running_median(x0f, short_window),
                                hampel(x0f, hampel_half_window, 3.0), np.ones(n, np.bool_))
        return vote, kept, True, 0, np.empty(0)
    s = sosfiltfilt_odd(sos, zi, running_median(x1, windows[0]), padlen)
    current, kept, ran = despiked(x0, s, spline_lam, iterations, threshold)
    if not ran:
        return x1, finite.copy(), False, 0, np.empty(0)
    window = _adapted_window(sosfiltfilt_odd(sos, zi, current, padlen), windows, WINDOW_LOSS)
    filled = _filled(x0, current)
    long_median = running_median(filled, window)
    if window == windows[0] and _replaced_share(kept, finite) <= FIVE_VOTE_SHARE:
        current = _median_of_five(current, x1, long_median,
                                  running_median(filled, _five_vote_window(windows[0])),
                                  hampel(filled, hampel_half_window, 3.0), finite)
    else:
        current = _median_of_three(current, x1, long_median, finite)
    return current, kept, True, window, long_median


#: The median of five votes only where the smoother replaced at most this share of the
#: measured samples (chosen on the tuning seeds: 0.10-0.14 a plateau; dense spikes, where
#: a short window follows the spikes, replace 0.09-0.24, most above 0.13).
FIVE_VOTE_SHARE = 0.12


def five_vote_window(half_period_window: int) -> int:
    """Odd length of the median of five's short running median: 0.6 of the half-period
    window's half-width on each side (15 samples for 25)."""
    return 2 * ((half_period_window // 2) * 3 // 5) + 1


_five_vote_window = njit(cache=True)(five_vote_window)


@njit(cache=True)
def _replaced_share(kept, finite):
    """Share of the measured samples the smoother did not keep."""
    n_finite = 0
    n_kept = 0
    for i in range(kept.shape[0]):
        n_finite += finite[i]
        n_kept += kept[i]
    return 1.0 - n_kept / n_finite if n_finite else 0.0


@njit(cache=True)
def _median_of_five(fit, x1, long_median, short_median, hampel_x0, finite):
    """Per-sample median of five arrays where ``finite``, ``fit`` elsewhere."""
    out = fit.copy()
    v = np.empty(5)
    for i in range(fit.shape[0]):
        if finite[i]:
            v[0], v[1], v[2], v[3], v[4] = (fit[i], x1[i], long_median[i], short_median[i],
                                            hampel_x0[i])
            for j in range(1, 5):  # insertion sort of five values
                t = v[j]
                m = j - 1
                while m >= 0 and v[m] > t:
                    v[m + 1] = v[m]
                    m -= 1
                v[m + 1] = t
            out[i] = v[2]
    return out


@njit(cache=True)
def _adapted_window(s, windows, loss):
    """The longest of ``windows`` (shortest first) reached while each one's running median
    of the band-limited fit ``s`` differs from ``s`` by less than ``loss`` times its
    variance: the vibration a running median of that length would cost, measured on the
    fit. At low speed the fit is smooth and the speckle noise slow, and the median of
    three needs a longer running median to outvote it (measured, docs/separation.md).

    ``s`` is band-limited to f_H, sampled at least 4 times faster than its Nyquist rate
    at the defaults (25 at 100 kHz), so the check runs on every ``step``-th sample
    (``windows[0] // 6``, 4 at 2 kHz, 100 kHz) with windows ``step`` times shorter: a
    running median of a smooth signal moves each value across the whole window, O(N k).
    """
    step = max(1, windows[0] // 6)
    sd = s[::step].copy()
    n = sd.shape[0]
    centred = sd - np.mean(sd)
    variance = np.dot(centred, centred)
    chosen = windows[0]
    for j in range(1, windows.shape[0]):
        half = max(1, (windows[j] // 2 + step // 2) // step)  # half-window, rounded
        smoothed = running_median(sd, 2 * half + 1)
        change = 0.0
        for i in range(n):
            change += (smoothed[i] - sd[i]) ** 2
        if not change < loss * variance:
            break
        chosen = windows[j]
    return chosen


@njit(cache=True)
def _interpolated(x0, finite):
    """x0 with its NaN samples linearly interpolated (nearest value beyond the ends)."""
    out = x0.copy()
    n = x0.shape[0]
    last = -1
    for i in range(n):
        if finite[i]:
            if last < 0:
                out[:i] = x0[i]
            elif i - last > 1:
                for j in range(last + 1, i):
                    out[j] = x0[last] + (x0[i] - x0[last]) * (j - last) / (i - last)
            last = i
    out[last + 1:] = x0[last]
    return out


@njit(cache=True)
def _filled(x0, fit):
    """x0 with its NaN samples replaced by ``fit``'s values."""
    out = x0.copy()
    for i in range(x0.shape[0]):
        if np.isnan(out[i]):
            out[i] = fit[i]
    return out


@njit(cache=True)
def _median_of_three(fit, x1, rm, finite):
    """Per-sample median of three arrays where ``finite``, ``fit`` elsewhere (a dropout
    holds no measurement to vote on: the band-limited fit bridges it)."""
    out = fit.copy()
    for i in range(fit.shape[0]):
        if finite[i]:
            lo, hi = min(fit[i], x1[i]), max(fit[i], x1[i])
            out[i] = min(max(lo, rm[i]), hi)
    return out


def refine(x0: np.ndarray, x1: np.ndarray, fs_hz: float, f_high_hz: float, order: int,
           threshold: float, iterations: int, min_kurtosis: float
           ) -> tuple[np.ndarray, np.ndarray | None]:
    """The despiking and median of three of the module docstring from the imputed x1:
    (new x1, kept: the samples the smoother kept, x0 exactly).

    ``x0`` may hold NaN (never kept); ``x1`` is finite. ``x1`` is returned unchanged
    (``kept``: None) with ``iterations = 0``, a residual of round-off size or a residual
    scale of 0 (more than half the
    residuals exactly 0, e.g. a constant segment). The start, a fit no spike narrower
    than half a period of f_H can pull, is the low-pass of the running median of x1
    (the mixture's likelihood is not convex; the paper's x1 itself still holds the wide
    spikes Step 1 missed).
    """
    current, kept, _, _ = refine_with_window(x0, x1, fs_hz, f_high_hz, order, threshold,
                                          iterations, min_kurtosis)
    return current, kept


def refine_with_window(x0: np.ndarray, x1: np.ndarray, fs_hz: float, f_high_hz: float,
                       order: int, threshold: float, iterations: int, min_kurtosis: float
                       ) -> tuple[np.ndarray, np.ndarray | None, int, np.ndarray]:
    """:func:`refine`, its vote's running-median length and that running median of the
    filled x0 (the Wiener filter's first pilot); 0 and an empty array where the
    despiking did not run (nothing refined or the light-tailed vote)."""
    sos, zi = butterworth(int(order), float(f_high_hz), float(fs_hz), "lowpass")
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    x1 = np.ascontiguousarray(x1, dtype=np.float64)
    current, kept, ran, window, long_median = _refine_kernel(
        x0, x1, sos, zi, pad_length(x0.shape[0], f_high_hz, fs_hz), float(threshold),
        int(iterations), float(min_kurtosis), candidate_windows(fs_hz, f_high_hz),
        *short_windows(fs_hz, f_high_hz), spline_lambda(CUTOFF_RATIO * f_high_hz, fs_hz))
    return (current, kept, int(window), long_median) if ran else (x1, None, 0, np.empty(0))
