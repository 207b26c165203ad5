"""A channel's samples read in large blocks for many short, mostly increasing slices.

The passage features (:func:`railldv.runs.outputs.passage_table`) take, sleeper by
sleeper, a stretch of a few pitches from the LDV and force channels, three times over
(pitch spectra, sleeper and ballast levels, quasi-static mean): 1 750 small reads of
the bench recording. :class:`BlockCache` serves those slices from the last block it
read (at least two ``block_rows`` long, starting at the slice), so each pass reads
the channel about once, in a few large reads; the samples are the same.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from railldv.io.hdf5 import _Sliced
from railldv.recording import SAMPLE_CHUNK_ROWS

#: Rows of a block: 16 storage chunks (4 MB of float32 per column).
BLOCK_ROWS = 16 * SAMPLE_CHUNK_ROWS


class BlockCache(_Sliced):
    """``data`` (anything with ``shape`` that slices, e.g. an open dataset) read in
    blocks; a slice of consecutive rows shorter than a block is a copy out of the
    block holding it, anything else is read from ``data`` as it is."""

    def __init__(self, data: Any, block_rows: int = BLOCK_ROWS) -> None:
        self._data = data
        self.shape = tuple(data.shape)
        self.dtype = data.dtype
        self._rows = max(1, int(block_rows))
        self._first = 0
        self._block: np.ndarray | None = None

    def __getitem__(self, key: Any) -> np.ndarray:
        if not (isinstance(key, slice) and key.step in (None, 1)):
            return np.asarray(self._data[key])
        start, stop, _ = key.indices(self.shape[0])
        if stop - start <= 0 or stop - start > self._rows:
            return np.asarray(self._data[start:stop])
        block = self._block
        if block is None or start < self._first or stop > self._first + block.shape[0]:
            last = min(start + 2 * self._rows, self.shape[0])
            block = self._block = np.asarray(self._data[start:last])
            self._first = start
        return block[start - self._first: stop - self._first].copy()
