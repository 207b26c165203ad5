"""BlockCache: the same samples as the channel for any slice, read in few large reads."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from railldv.io.block_cache import BlockCache


class _Counting:
    """An array that counts the reads made of it."""

    def __init__(self, values: np.ndarray) -> None:
        self.values, self.shape, self.dtype, self.reads = values, values.shape, values.dtype, 0

    def __getitem__(self, key):
        self.reads += 1
        return self.values[key]


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.integers(-5, 1100), st.integers(-5, 1100)), min_size=1,
                max_size=30), st.integers(1, 300), st.integers(1, 3))
def test_every_slice_is_the_channels(slices, block_rows, columns):
    values = np.arange(1000 * columns, dtype=np.float32).reshape(1000, columns).squeeze()
    cache = BlockCache(_Counting(values), block_rows)
    assert cache.shape == values.shape and len(cache) == 1000
    for a, b in slices:
        np.testing.assert_array_equal(cache[a:b], values[a:b])


def test_increasing_short_slices_read_the_channel_about_once():
    source = _Counting(np.arange(100_000.0))
    cache = BlockCache(source, 1000)
    for start in range(0, 99_000, 300):
        got = cache[start:start + 900]
        got[:] = -1  # a copy: the cache's block is not the caller's to change
    assert source.reads <= 100_000 // 1000 + 1
    np.testing.assert_array_equal(cache[start:start + 900], np.arange(start, start + 900.0))
