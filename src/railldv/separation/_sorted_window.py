"""Numba kernels over a sorted sliding window: the running median and the Hampel identifier.

Both keep the window sorted from sample to sample (one value out, one in) instead of
sorting it at every sample: O(k) per sample for a window of k, with the positions found
by a count the compiler vectorises and the values moved once
(:func:`_replace_sorted`). The robust method's votes and the Wiener filter's pilot
(:mod:`~railldv.separation.robust`, :mod:`~railldv.separation.wiener`) take their medians
here; the results equal SciPy's (tests/separation/test_fast_selection.py,
tests/separation/test_fused.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from railldv.separation._selection import MAD_TO_SIGMA


@njit(cache=True, inline="always")
def _reflected(m, n):
    """Index m of a signal of n samples reflected at 0, then at n - 1 (x[-1] = x[1])."""
    m = abs(m)
    return m if m < n else max(2 * (n - 1) - m, 0)


@njit(cache=True, inline="always")
def _replace_sorted(window, old, new):
    """Replace one copy of ``old`` by ``new`` in the sorted ``window``, in place; only the
    values between the two positions move (once). Both positions are counts (values below
    ``old``, values up to ``new``) taken in one branch-free pass the compiler vectorises:
    a binary search's branches go either way at random on a noisy signal (the running
    median 1.6-1.9x slower at 25-101 samples, measured; comparing each value while moving
    them: slower still). The moves index with unsigned integers, which numba does not
    check for negative (wrap-around) indices, so that they vectorise too (the running
    median 1.3x faster at 25 samples, 1.9x at 51, 2.6x at 201, measured). A sorted array is
    unique to its values, so which copy of a repeated value moves does not matter."""
    j = 0  # the first index with window[j] >= old: a copy of old
    up_to_new = 0
    for m in range(window.shape[0]):
        v = window[m]
        j += v < old
        up_to_new += v <= new
    U = np.uint64
    if new >= old:
        t = up_to_new - 1  # old leaves j, so the values up to new end one lower
        for m in range(U(j), U(t)):
            window[m] = window[m + U(1)]
    else:
        t = up_to_new  # the first index above new, at most j
        for m in range(U(t), U(j)):  # window[j..t+1] = window[j-1..t], from the top down
            top = U(j) + U(t) - m
            window[top] = window[top - U(1)]
    window[U(t)] = new


@njit(cache=True)
def hampel(x, half_window, n_sigmas):
    """Hampel identifier: x[i] replaced by the median of x[i-h..i+h] where it is more than
    ``n_sigmas`` scaled MADs of that window from it. Edges by reflection (x[-1] = x[1]), as
    :func:`~railldv.separation.baselines.hampel_filter`: a nearest-value extension would
    give an end sample a MAD of 0 and keep a spike there, which the zero-phase filter's
    odd extension then spreads (measured: -0.08 correlation on a scatterer segment).

    ``x`` finite. The window is kept sorted from sample to sample (one value out, one
    in); its MAD is the h-th smallest distance to the median, found by merging the
    distances below and above the median, which are sorted already: O(h) per sample.
    """
    n = x.shape[0]
    h = half_window
    k = 2 * h + 1
    out = x.copy()
    window = np.empty(k)
    for j in range(k):
        window[j] = x[_reflected(j - h, n)]
    window.sort()
    for i in range(n):
        if i > 0:
            _replace_sorted(window, x[_reflected(i - 1 - h, n)], x[_reflected(i + h, n)])
        med = window[h]
        below, above = h - 1, h + 1  # distance 0 (the median itself) is the smallest
        mad = 0.0
        for _ in range(h):
            if above >= k or (below >= 0 and med - window[below] <= window[above] - med):
                mad = med - window[below]
                below -= 1
            else:
                mad = window[above] - med
                above += 1
        if abs(x[i] - med) > n_sigmas * MAD_TO_SIGMA * mad:
            out[i] = med
    return out


@njit(cache=True)
def running_median(x, k):
    """Running median over ``k`` (odd) samples, edges by nearest-value extension; equal to
    ``scipy.ndimage.median_filter(x, size=k, mode="nearest")`` (``x`` finite). A sorted
    window updated by one replacement per sample (:func:`_replace_sorted`): O(N k)."""
    n = x.shape[0]
    h = k // 2
    out = np.empty(n)
    window = np.empty(k)
    for j in range(k):
        window[j] = x[min(max(j - h, 0), n - 1)]
    window.sort()
    out[0] = window[h]
    for i in range(1, n):
        _replace_sorted(window, x[min(max(i - 1 - h, 0), n - 1)], x[min(i + h, n - 1)])
        out[i] = window[h]
    return out
