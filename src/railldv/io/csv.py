"""CSV source: one channel per column, named by its header.

Columns may have different lengths (ragged): trailing empty cells are dropped,
so one file can hold the LDV samples beside the shorter camera time lists.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from railldv.errors import RecordingError
from railldv.io.base import Source
from railldv.io.mapping import CsvOptions


class CsvSource(Source):
    """A CSV file read into memory with pandas."""

    format = "csv"

    def __init__(self, path: Path, options: CsvOptions | None = None) -> None:
        super().__init__(path)
        options = options or CsvOptions()
        try:
            # pandas' C parser: numeric columns come out as float64 without text copies.
            frame = pd.read_csv(path, sep=options.delimiter, skiprows=options.skip_rows,
                                comment=options.comment, skipinitialspace=True)
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError,
                OSError) as exc:
            raise RecordingError(f"{path}: cannot read as CSV ({exc})") from None
        frame.columns = [str(c).strip() for c in frame.columns]
        self.frame = frame

    def names(self) -> list[str]:
        return list(self.frame.columns)

    def channel(self, name: str, field: str = "channel") -> np.ndarray:
        if name not in self.frame.columns:
            raise self.missing(name, field)
        column = self.frame[name]
        values = pd.to_numeric(column, errors="coerce")
        bad = np.flatnonzero(values.isna().to_numpy() & column.notna().to_numpy())
        if bad.size:
            row = int(bad[0])
            raise RecordingError(
                f"{self.path}: {field}: column {name!r} row {row + 1} holds "
                f"{str(column.iloc[row]).strip()!r}, not a number"
            )
        out = values.to_numpy(np.float64)
        # Ragged columns: cut the empty cells at the end (an empty cell inside stays NaN
        # and is reported when the recording is checked).
        filled = np.flatnonzero(~np.isnan(out))
        return out[: filled[-1] + 1 if filled.size else 0]
