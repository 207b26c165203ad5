"""Long line series drawn at the resolution they are seen at.

A line of N points across a panel of P pixel columns (N >> P) paints, in each column,
the vertical span from the column's least to its greatest value and the joins to the
next column. :func:`pixel_envelope` keeps exactly those points: per column the first
and last sample (the joins) and the least and greatest (the span), in their order, so
the drawn line covers the same pixels (visually lossless) with at most 4 P points
instead of N. Agg's own path simplification still walks every point at every draw.
"""

from __future__ import annotations

import numpy as np


def pixel_envelope(x: np.ndarray, y: np.ndarray, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) reduced to the first, least, greatest and last point of each of ``columns``
    equal runs of consecutive samples, in sample order; the series itself when it is
    no longer than 4 ``columns`` points. NaN values are kept where they are (they break
    the line) by leaving series with NaN whole."""
    x, y = np.asarray(x), np.asarray(y)
    n = y.size
    if columns < 1 or n <= 4 * columns or not np.all(np.isfinite(y)):
        return x, y
    edges = np.linspace(0, n, columns + 1).astype(np.int64)
    starts, stops = edges[:-1], edges[1:]
    ranks = np.arange(n) - np.repeat(starts, stops - starts)
    low = starts + _argext(y, starts, stops, ranks, np.minimum)
    high = starts + _argext(y, starts, stops, ranks, np.maximum)
    keep = np.unique(np.concatenate([starts, stops - 1, low, high]))
    return x[keep], y[keep]


def _argext(y: np.ndarray, starts: np.ndarray, stops: np.ndarray, ranks: np.ndarray,
            ufunc: np.ufunc) -> np.ndarray:
    """Position within each run [starts, stops) of its first least (np.minimum) or
    greatest (np.maximum) value."""
    extreme = ufunc.reduceat(y, starts)
    at = y == np.repeat(extreme, stops - starts)
    first = np.full(starts.size, np.iinfo(np.int64).max)
    np.minimum.at(first, np.searchsorted(starts, np.flatnonzero(at), side="right") - 1,
                  ranks[at])
    return first
