"""Block results gathered into one recording's arrays as they arrive, in bounded memory.

:class:`BlockCombiner` holds the recording's per-segment and per-sleeper arrays,
preallocated from the segment plan's shape, and copies each
:class:`~railldv.processing.blocks.BlockResult` into its rows when it is
:meth:`~BlockCombiner.add`\\ ed, in any order (workers finish out of order), so
the driver never holds the list of block results beside the combined arrays.
The values are the block results' own: combining the blocks in any order gives
the arrays :func:`numpy.concatenate` of the blocks in task order gives.

:class:`BlockTally` keeps only what the recording's summary needs (counts, the first
failure messages, the trackside rows) and :class:`SpectrumStrip` the spectrum strip of
Fig. 9c-d averaged into at most :data:`MAX_STRIP_COLUMNS` columns: together they let a
run stream its sleeper rows out block by block (:mod:`railldv.runs.stream`) and keep
nothing per segment.
"""

from __future__ import annotations

import bisect
from typing import Any

import numpy as np

from railldv.errors import InvalidParameterError
from railldv.processing.blocks import BlockResult

#: Failure messages kept per recording (the first ones in sleeper order).
MAX_RECORDING_MESSAGES = 10

#: Columns of the spectrum strip (Fig. 9c-d): more sleepers are averaged into this many.
MAX_STRIP_COLUMNS = 2048


class BlockTally:
    """Which of ``n_sleepers`` have their block, and the summary's counts and messages."""

    def __init__(self, n_sleepers: int) -> None:
        self.filled = np.zeros(int(n_sleepers), bool)
        self.trackside_rows: list[dict[str, Any]] = []
        self.n_failures = 0
        self.n_body_uncovered = 0
        self._messages: list[tuple[int, tuple[str, ...]]] = []  # (first sleeper, messages)

    def rows(self, result: BlockResult) -> slice:
        return slice(result.first_sleeper, result.first_sleeper + result.dominant_hz.shape[0])

    def add(self, result: BlockResult) -> None:
        """Count one block (each block once)."""
        rows = self.rows(result)
        if rows.stop > self.filled.shape[0] or self.filled[rows].any():
            raise InvalidParameterError(
                f"block at sleeper {result.first_sleeper} is outside the recording or "
                "was added twice")
        self.filled[rows] = True
        self.trackside_rows.extend(result.trackside_rows)
        self.n_failures += int(result.n_failures)
        self.n_body_uncovered += int(np.count_nonzero(result.body_uncovered))
        if result.messages:
            bisect.insort(self._messages, (result.first_sleeper, tuple(result.messages)))
            self._trim_messages()

    def _trim_messages(self) -> None:
        kept, count = [], 0
        for first, messages in self._messages:
            if count >= MAX_RECORDING_MESSAGES:
                break
            kept.append((first, messages))
            count += len(messages)
        self._messages = kept

    @property
    def messages(self) -> tuple[str, ...]:
        """The first failure messages, in sleeper order (as many as the blocks kept)."""
        return tuple(m for _, ms in self._messages for m in ms)[:MAX_RECORDING_MESSAGES]

    def check_complete(self) -> None:
        if not self.filled.all():
            missing = int(np.flatnonzero(~self.filled)[0])
            raise InvalidParameterError(f"no block result for sleeper {missing}")


class BlockCombiner(BlockTally):
    """The arrays of ``n_sleepers`` x ``n_offsets`` segments, filled one block at a time."""

    def __init__(self, n_sleepers: int, n_offsets: int, spectrum_points: int) -> None:
        super().__init__(n_sleepers)
        n = int(n_sleepers)
        self.rms_vibration = np.full((n, n_offsets), np.nan)
        self.rms_noise = np.full((n, n_offsets), np.nan)
        self.vibration_se = np.full((n, n_offsets), np.nan)
        self.failed = np.zeros((n, n_offsets), bool)
        self.spectra = np.full((n, spectrum_points), np.nan, np.float32)
        self.dominant_hz = np.full(n, np.nan)
        self.body_uncovered = np.zeros(n, bool)

    def add(self, result: BlockResult) -> None:
        """Copy one block's results into its rows (each block once)."""
        super().add(result)
        rows = self.rows(result)
        for name in ("rms_vibration", "rms_noise", "vibration_se", "failed", "spectra",
                     "dominant_hz", "body_uncovered"):
            getattr(self, name)[rows] = getattr(result, name)


def strip_edges(n_sleepers: int, max_columns: int = MAX_STRIP_COLUMNS) -> np.ndarray:
    """First sleeper of each strip column and the end: one column per sleeper up to
    ``max_columns``, else ``max_columns`` runs of consecutive sleepers (sizes differing by
    at most one)."""
    n = int(n_sleepers)
    if n <= max_columns:
        return np.arange(n + 1, dtype=np.int64)
    return np.linspace(0, n, max_columns + 1).astype(np.int64)


class SpectrumStrip:
    """The mean amplitude spectrum per strip column (:func:`strip_edges`), block by block.

    Each column's mean is over its sleepers with a positive amplitude at that frequency
    (NaN where none): what :func:`railldv.viz.recording.strip_levels` computes from the
    whole (sleepers, frequencies) array, here without holding it.
    """

    def __init__(self, n_sleepers: int, points: int,
                 max_columns: int = MAX_STRIP_COLUMNS) -> None:
        self.edges = strip_edges(n_sleepers, max_columns)
        n_columns = len(self.edges) - 1
        self._sum = np.zeros((n_columns, points))
        self._count = np.zeros((n_columns, points), np.int64)

    def add(self, first_sleeper: int, spectra: np.ndarray) -> None:
        """Fold the spectra (rows: sleepers from ``first_sleeper``) into their columns."""
        amp = np.asarray(spectra, float)
        stop = first_sleeper + amp.shape[0]
        lo = int(np.searchsorted(self.edges, first_sleeper, side="right")) - 1
        for col in range(max(lo, 0), len(self.edges) - 1):
            a, b = max(self.edges[col], first_sleeper), min(self.edges[col + 1], stop)
            if a >= b:
                if self.edges[col] >= stop:
                    break
                continue
            part = amp[a - first_sleeper:b - first_sleeper]
            positive = part > 0
            self._sum[col] += np.where(positive, part, 0.0).sum(axis=0)
            self._count[col] += positive.sum(axis=0)

    def mean_amplitude(self) -> np.ndarray:
        """(columns, frequencies) mean amplitude [m/s]; NaN where no sleeper has one."""
        return np.divide(self._sum, self._count, out=np.full(self._sum.shape, np.nan),
                         where=self._count > 0)
