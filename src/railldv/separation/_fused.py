"""Steps 1-3 (and the default's refinement) of one segment in one numba call.

:func:`~railldv.separation.method.separate` on a 720-sample segment spent about a sixth
of its time between its kernels (wrappers, checks, boxing a dozen arrays out of numba).
For the common case, the numba ARIMA backend and a segment without dropouts, the same
kernels run here back to back in one call; the result is bit for bit that of the
step-by-step path (``method._separate_stepwise``, tests/separation/test_fused.py),
which still serves every other case (dropouts, the statsmodels backend, P = 0).

Numba alone would key the on-disk cache of :func:`separate_kernel` on this file, not on
the kernels it calls from other modules: after a change to ``robust._refine_kernel`` (or
another callee) a warm cache ran the old code here while the step-by-step path ran the
new one (measured, when the median of five was added). :mod:`railldv._kernel_cache` keys
every railldv kernel on all of railldv's kernel modules, so any such change rebuilds it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit

from railldv.separation import robust, spectral, wiener
from railldv.separation._estimate import fit_arima
from railldv.separation._kalman import impute_bidirectional
from railldv.separation.filters import step3_kernel, step3_settings
from railldv.separation.spikes import _label_complete

_LARGEST = np.finfo(np.float64).max


@njit(cache=True, inline="always")
def _saturated(v):
    """``v`` with +-inf (an overflow) replaced by +-the largest float (NaN stays NaN)."""
    if v > _LARGEST:
        return _LARGEST
    if v < -_LARGEST:
        return -_LARGEST
    return v


@njit(cache=True)
def scaled_parts(x0, x1s, x2s, xi2s, labelled, scale):
    """Rows (imputed, vibration, small spikes, large spikes, noise) of a segment separated
    at ``x0 / scale``: x1, x2 and xi2 times ``scale``, saturating at +-the largest float
    (the filters overshoot a step by a few per cent, which near +-DBL_MAX is not
    representable; exact everywhere else); imputed is exactly x0 where unlabelled;
    xi1 = x0 - x1 and xi = xi1 + xi2 (saturating too). One pass, one array out."""
    n = x0.shape[0]
    out = np.empty((5, n))
    for i in range(n):
        imputed = _saturated(x1s[i] * scale) if labelled[i] else x0[i]
        small = _saturated(xi2s[i] * scale)
        large = _saturated(x0[i] - imputed)
        out[0, i] = imputed
        out[1, i] = _saturated(x2s[i] * scale)
        out[2, i] = small
        out[3, i] = large
        out[4, i] = _saturated(large + small)
    return out


@njit(cache=True)
def noise_parts(raw, imputed, small):
    """(xi1 = raw - imputed, xi = xi1 + small), saturating as :func:`scaled_parts`."""
    n = raw.shape[0]
    large, noise = np.empty(n), np.empty(n)
    for i in range(n):
        large[i] = _saturated(raw[i] - imputed[i])
        noise[i] = _saturated(large[i] + small[i])
    return large, noise


@lru_cache(maxsize=64)
def kernel_settings(p, fs_hz: float, n: int) -> tuple:
    """The arguments of :func:`separate_kernel` after ``(x0, scale, n_labels)`` for
    :class:`~railldv.config.SeparationParams` ``p`` (frozen, so hashable)."""
    step3 = step3_settings(fs_hz, p.f_low_hz, p.f_high_hz, p.filter_order, n)
    low, low_zi, _, _, pad, *_ = step3  # the refinement's low-pass is Step 3's
    return (p.ar_order, p.diff_order, p.ma_order, p.method == "robust", low, low_zi, pad,
            float(p.robust_threshold), int(p.robust_iterations),
            float(p.robust_min_kurtosis), robust.candidate_windows(fs_hz, p.f_high_hz),
            *robust.short_windows(fs_hz, p.f_high_hz),
            robust.spline_lambda(robust.CUTOFF_RATIO * p.f_high_hz, fs_hz),
            float(p.robust_floor_subtraction), spectral.bins(n, fs_hz, p.f_low_hz, p.f_high_hz),
            int(p.robust_wiener_passes), wiener.pilot_windows(fs_hz, p.f_high_hz),
            step3)


@njit(cache=True)
def separate_kernel(x0, scale, n_labels, ar, d, ma, refine, low, low_zi, pad, threshold,
                    iterations, min_kurtosis, windows, short_window, hampel_half, spline_lam,
                    subtraction, floor_bins, wiener_passes, pilot_windows, step3):
    """One segment without NaN, 1 <= n_labels <= N: (rows of :func:`scaled_parts`,
    labelled, the models' coefficients (forward AR, MA, backward AR, MA), forward
    (sigma2, mean, status), backward (sigma2, mean, status), samples left unpredicted).

    The step-by-step path's kernels in its order: labels, ARIMA fits forwards and
    backwards, the bidirectional imputation, the refinement (``refine``) and, where it
    ran, the noise-floor subtraction (:func:`~railldv.separation.spectral.shrink_kernel`)
    and, where :func:`~railldv.separation.wiener.applies`, the Wiener filter
    (:func:`~railldv.separation.wiener.wiener_kernel`, x1's spectral lines kept), Step 3
    (:func:`~railldv.separation.filters.step3_kernel`)."""
    n = x0.shape[0]
    xs = x0 / scale
    labelled = _label_complete(xs, n_labels)
    phi_f, theta_f, s2_f, mean_f, st_f = fit_arima(xs, ar, d, ma)
    phi_b, theta_b, s2_b, mean_b, st_b = fit_arima(xs[::-1].copy(), ar, d, ma)
    x1 = np.empty(n)
    n_lost = impute_bidirectional(xs, labelled, phi_f, theta_f, s2_f, phi_b, theta_b, s2_b,
                                  d, mean_f, x1)
    coefs = np.concatenate((phi_f, theta_f, phi_b, theta_b))
    forward = (s2_f, mean_f, st_f)
    backward = (s2_b, mean_b, st_b)
    if n_lost:
        return np.empty((5, 0)), labelled, coefs, forward, backward, n_lost
    shrink = False
    shrunk = x1
    low_shrunk = np.empty(0)  # LP(shrunk) where the Wiener filter computed it
    if refine:
        current, _, ran, window, long_median = robust._refine_kernel(
            xs, x1, low, low_zi, pad, threshold, iterations, min_kurtosis, windows,
            short_window, hampel_half, spline_lam)
        if ran:  # the samples the refinement changed are the labels
            x1 = shrunk = current
            for i in range(n):
                labelled[i] = not (current[i] == xs[i])
            if subtraction > 0:
                shrink = True
                shrunk = spectral.shrink_kernel(x1, subtraction, *floor_bins)
            if wiener_passes > 0 and wiener.applies(window, windows):  # x0 has no NaN here
                shrink = True
                shrunk, low_shrunk = wiener.wiener_kernel(
                    shrunk, xs, long_median, window, pilot_windows, low, low_zi, pad,
                    wiener_passes, floor_bins[2], floor_bins[3])
    x2, xi2 = step3_kernel(x1, shrunk, shrink, low_shrunk, *step3)
    return scaled_parts(x0, x1, x2, xi2, labelled, scale), labelled, coefs, forward, backward, 0
