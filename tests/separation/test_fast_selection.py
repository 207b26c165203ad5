"""The running median's window update (positions found by counting ranks in one pass)
pinned to ``scipy.ndimage.median_filter`` at the median of three's window lengths (25-101
samples) and the Hampel identifier's, on random, tied, sorted and smooth inputs."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from railldv.separation import robust

_LENGTHS = st.integers(1, 400)


def _segment(kind: str, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if kind == "random":
        return rng.standard_t(2, n)
    if kind == "ties":
        return rng.integers(-3, 4, n).astype(float)
    if kind == "sorted":
        return np.sort(rng.standard_normal(n))[:: 1 if seed % 2 else -1].copy()
    return np.sin(np.arange(n) * rng.uniform(0.01, 0.3))  # smooth: values move across


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(["random", "ties", "sorted", "smooth"]), _LENGTHS,
       st.sampled_from([3, 5, 25, 37, 51, 77, 101]), st.integers(0, 2**31))
def test_running_median_at_the_candidate_windows_is_scipys(kind, n, k, seed):
    x = _segment(kind, n, seed)
    assert np.array_equal(robust.running_median(x, k),
                          ndimage.median_filter(x, size=k, mode="nearest"))
