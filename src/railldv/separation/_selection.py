"""Selection of the k-th smallest value in place: the median of the robust default's MAD
scale (:func:`railldv.separation.smoother._mad`) without a full sort."""

from __future__ import annotations

from numba import njit

#: 1 / Phi^-1(3/4): the MAD of a Gaussian times this is its sigma.
MAD_TO_SIGMA = 1.4826


@njit(cache=True)
def _select(a, k):
    """a[k] after a partial sort of ``a`` in place: a[:k] <= a[k] <= a[k+1:]. ``a``
    without NaN. Branch-free Lomuto partitions (a data-dependent branch per value
    mispredicts half the time), with Hoare's partition to finish should they not
    converge (many equal values make Lomuto's quadratic)."""
    n = a.shape[0]
    budget = 8  # 8 + 2 log2(n) partitions: a median-of-three pivot rarely needs more
    while n > 0:
        budget += 2
        n >>= 1
    lo, hi = _select_lomuto(a, k, 0, a.shape[0] - 1, budget)
    _select_hoare(a, k, lo, hi)
    return a[k]


@njit(cache=True, inline="always")
def _median_of_three_to(a, lo, mid, hi):
    """Order a[lo], a[mid], a[hi] so that a[mid] holds their median."""
    if a[mid] < a[lo]:
        a[mid], a[lo] = a[lo], a[mid]
    if a[hi] < a[lo]:
        a[hi], a[lo] = a[lo], a[hi]
    if a[hi] < a[mid]:
        a[hi], a[mid] = a[mid], a[hi]


@njit(cache=True)
def _select_lomuto(a, k, lo, hi, budget):
    """At most ``budget`` Lomuto partitions towards a[k]; returns the window left (lo, hi)."""
    while hi > lo and budget > 0:
        budget -= 1
        mid = (lo + hi) >> 1
        _median_of_three_to(a, lo, mid, hi)
        a[mid], a[hi] = a[hi], a[mid]  # the pivot waits at hi
        pivot = a[hi]
        store = lo  # a[lo:store] < pivot <= a[store:i]
        for i in range(lo, hi):
            v = a[i]
            a[i] = a[store]
            a[store] = v
            store += v < pivot
        a[hi] = a[store]
        a[store] = pivot
        if store == k:
            return k, k
        if k < store:
            hi = store - 1
        else:
            lo = store + 1
    return lo, hi


@njit(cache=True)
def _select_hoare(a, k, lo, hi):
    """Hoare's quickselect of a[k] within a[lo:hi+1] (median-of-three pivot)."""
    while hi > lo:
        mid = (lo + hi) >> 1
        _median_of_three_to(a, lo, mid, hi)
        pivot = a[mid]
        i, j = lo, hi
        while i <= j:
            while a[i] < pivot:
                i += 1
            while a[j] > pivot:
                j -= 1
            if i <= j:
                a[i], a[j] = a[j], a[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            break


@njit(cache=True)
def median_in_place(a):
    """``np.median(a)`` (the same value: the mean of the two middle values computed as
    (lo + hi) / 2) of a non-empty array without NaN, reordering ``a``."""
    n = a.shape[0]
    half = n >> 1
    hi = _select(a, half)
    if n & 1:
        return hi
    lo = a[0]
    for i in range(1, half):  # a[:half] <= a[half]: its largest is the lower middle
        if a[i] > lo:
            lo = a[i]
    return (lo + hi) / 2
