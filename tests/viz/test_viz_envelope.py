"""pixel_envelope: a long line reduced to what each pixel column shows."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from railldv.viz._envelope import pixel_envelope


def _runs(n: int, columns: int) -> list[slice]:
    edges = np.linspace(0, n, columns + 1).astype(int)
    return [slice(a, b) for a, b in itertools.pairwise(edges)]


@settings(max_examples=60, deadline=None)
@given(n=st.integers(50, 3000), columns=st.integers(1, 40), seed=st.integers(0, 2**16),
       levels=st.integers(2, 1000))
def test_each_column_keeps_its_ends_and_extremes_in_order(n, columns, seed, levels):
    y = np.random.default_rng(seed).integers(0, levels, n).astype(float)  # ties too
    x = np.arange(n) * 0.5
    ex, ey = pixel_envelope(x, y, columns)
    if n <= 4 * columns:
        assert ex is x and ey is y
        return
    keep = np.rint(ex / 0.5).astype(int)
    assert np.all(np.diff(keep) > 0)  # in sample order, no point twice
    np.testing.assert_array_equal(ey, y[keep])  # the samples themselves
    assert ey.size <= 4 * columns
    for run in _runs(n, columns):
        inside = keep[(keep >= run.start) & (keep < run.stop)]
        seen = y[inside]
        # the joins to the neighbouring columns and the column's full vertical span
        assert inside[0] == run.start and inside[-1] == run.stop - 1
        assert seen.min() == y[run].min() and seen.max() == y[run].max()


def test_a_series_with_nan_is_drawn_whole():
    y = np.sin(np.arange(1000.0))
    y[500] = np.nan
    _, out = pixel_envelope(np.arange(1000.0), y, 10)
    assert out.size == 1000
