"""HDF5 source: channels are datasets named by path (``"ldv/velocity"``), read lazily.

This reads railldv's own canonical recordings (re-import one with another mapping:
rescaled, renamed or cut to other channels) and any other HDF5 file of 1-D or 2-D
numeric datasets. A dataset's ``fs_hz`` and ``t0_s`` attributes, which canonical
recordings carry, give its rate and start time when the mapping gives neither.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from railldv.errors import RecordingError
from railldv.io.base import Source
from railldv.io.hdf5 import Hdf5File


class Hdf5Source(Source):
    """An HDF5 file held open; each channel is the dataset itself (sliced on demand)."""

    format = "hdf5"

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        self.file = Hdf5File(path)

    def names(self) -> list[str]:
        return self.file.dataset_names()

    def channel(self, name: str, field: str = "channel") -> Any:
        if name not in self.file:
            raise self.missing(name, field)
        ds = self.file.dataset(name)
        if ds.dtype.kind not in "fiub" or ds.ndim not in (1, 2):
            raise RecordingError(f"{self.path}: {field}: dataset {name!r} (shape {ds.shape}, "
                                 f"dtype {ds.dtype}) is not a numeric vector or matrix")
        return ds

    def rate_hint(self, name: str) -> tuple[float | None, float]:
        attrs = self.file.attrs(name) if name in self.file else {}
        t0 = _number(attrs.get("t0_s"))
        rate = _number(attrs.get("fs_hz"))
        return (rate if rate is not None and rate > 0 else None), (t0 or 0.0)

    def close(self) -> None:
        self.file.close()


def _number(value: Any) -> float | None:
    try:
        out = float(value)
    except (TypeError, ValueError):
        return None
    return out if math.isfinite(out) else None
