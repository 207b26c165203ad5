"""Block results gathered into one recording's arrays as they arrive, in bounded memory.

:class:`BlockCombiner` holds the recording's per-segment and per-sleeper arrays,
preallocated from the segment plan's shape, and copies each
:class:`~railldv.processing.blocks.BlockResult` into its rows when it is
:meth:`~BlockCombiner.add`\\ ed, in any order (workers finish out of order), so
the driver never holds the list of block results beside the combined arrays.
The values are the block results' own: combining the blocks in any order gives
the arrays :func:`numpy.concatenate` of the blocks in task order gives.
"""

from __future__ import annotations

import bisect
from typing import Any

import numpy as np

from railldv.errors import InvalidParameterError
from railldv.processing.blocks import BlockResult

#: Failure messages kept per recording (the first ones in sleeper order).
MAX_RECORDING_MESSAGES = 10


class BlockCombiner:
    """The arrays of ``n_sleepers`` x ``n_offsets`` segments, filled one block at a time."""

    def __init__(self, n_sleepers: int, n_offsets: int, spectrum_points: int) -> None:
        n = int(n_sleepers)
        self.rms_vibration = np.full((n, n_offsets), np.nan)
        self.rms_noise = np.full((n, n_offsets), np.nan)
        self.failed = np.zeros((n, n_offsets), bool)
        self.spectra = np.full((n, spectrum_points), np.nan, np.float32)
        self.dominant_hz = np.full(n, np.nan)
        self.body_uncovered = np.zeros(n, bool)
        self.filled = np.zeros(n, bool)
        self.trackside_rows: list[dict[str, Any]] = []
        self.n_failures = 0
        self._messages: list[tuple[int, tuple[str, ...]]] = []  # (first sleeper, messages)

    def add(self, result: BlockResult) -> None:
        """Copy one block's results into its rows (each block once)."""
        rows = slice(result.first_sleeper, result.first_sleeper + result.dominant_hz.shape[0])
        if rows.stop > self.filled.shape[0] or self.filled[rows].any():
            raise InvalidParameterError(
                f"block at sleeper {result.first_sleeper} is outside the recording or "
                "was added twice")
        self.filled[rows] = True
        for name in ("rms_vibration", "rms_noise", "failed", "spectra", "dominant_hz",
                     "body_uncovered"):
            getattr(self, name)[rows] = getattr(result, name)
        self.trackside_rows.extend(result.trackside_rows)
        self.n_failures += int(result.n_failures)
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
