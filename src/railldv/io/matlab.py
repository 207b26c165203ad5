"""MATLAB source: variables (``"name"`` or struct fields ``"name.field"``).

Files up to v7.2 are read into memory with ``scipy.io.loadmat``
(:class:`Mat72Source`); v7.3 files are HDF5 and are read lazily with h5py
(:class:`Mat73Source`; MATLAB stores them column-major, so axes are reversed).
A vector may be a row or a column; for a matrix the longer axis is taken as
samples.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import h5py
import numpy as np
import scipy.io

from railldv.errors import RecordingError
from railldv.io.base import Source


class _LazyMatlabMatrix:
    """A v7.3 dataset seen with samples on axis 0."""

    def __init__(self, ds: h5py.Dataset) -> None:
        self._ds = ds
        a, b = ds.shape
        self._vector = min(a, b) == 1
        self._samples_on_last = b >= a  # h5py axes are MATLAB's reversed
        self.shape = (max(a, b),) if self._vector else ((b, a) if self._samples_on_last
                                                         else (a, b))
        self.dtype = np.dtype(np.float64)

    def __getitem__(self, key: Any) -> np.ndarray:
        if key == () or key is Ellipsis:
            key = slice(None)
        ds = self._ds
        if self._vector:
            out = ds[0, key] if ds.shape[0] == 1 else ds[key, 0]
        else:
            out = ds[:, key].T if self._samples_on_last else ds[key, :]
        return np.asarray(out, np.float64)


def _orient(name: str, value: np.ndarray) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value))
    if arr.ndim == 2 and min(arr.shape) == 1:
        arr = arr.ravel()
    elif arr.ndim == 2 and arr.shape[1] > arr.shape[0]:
        arr = arr.T
    if arr.ndim > 2:
        raise RecordingError(f"variable {name!r} has {arr.ndim} dimensions; expected 1 or 2")
    return arr


class Mat73Source(Source):
    """A MATLAB v7.3 file (HDF5): variables read lazily with h5py."""

    format = "mat"
    version = "7.3"

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        try:
            self._h5 = h5py.File(path, "r")
        except (OSError, ValueError) as exc:
            raise RecordingError(f"{path}: cannot read as a MATLAB file ({exc})") from None

    def names(self) -> list[str]:
        out: list[str] = []
        self._h5.visititems(lambda n, obj: out.append(n.replace("/", "."))
                            if isinstance(obj, h5py.Dataset) and not n.startswith("#")
                            else None)
        return out

    def channel(self, name: str, field: str = "channel") -> _LazyMatlabMatrix:
        node = self._h5.get("/".join(name.split(".")))
        if not isinstance(node, h5py.Dataset):
            raise self.missing(name, field)
        if node.dtype.kind not in "fiub" or node.ndim != 2:
            raise RecordingError(f"{self.path}: {field}: variable {name!r} is not a "
                                 "numeric vector or matrix")
        return _LazyMatlabMatrix(node)

    def close(self) -> None:
        self._h5.close()


class Mat72Source(Source):
    """A MATLAB file up to v7.2, read into memory with ``scipy.io.loadmat``."""

    format = "mat"
    version = "7.2"

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        try:
            self._vars: dict[str, Any] = scipy.io.loadmat(path, simplify_cells=True)
        except (OSError, ValueError, TypeError, NotImplementedError) as exc:
            raise RecordingError(f"{path}: cannot read as a MATLAB file ({exc})") from None

    def names(self) -> list[str]:
        return _flat_names(self._vars)

    def channel(self, name: str, field: str = "channel") -> np.ndarray:
        value: Any = self._vars
        for part in name.split("."):
            if not isinstance(value, dict) or part not in value:
                raise self.missing(name, field)
            value = value[part]
        arr = np.asarray(value)
        if arr.dtype.kind not in "fiub":
            raise RecordingError(f"{self.path}: {field}: variable {name!r} is not numeric "
                                 f"(MATLAB class gives dtype {arr.dtype})")
        try:
            return _orient(name, arr.astype(np.float64))
        except RecordingError as exc:
            raise RecordingError(f"{self.path}: {field}: {exc}") from None


def _flat_names(tree: dict[str, Any], prefix: str = "") -> list[str]:
    out = []
    for key, value in tree.items():
        if key.startswith("__"):
            continue
        if isinstance(value, dict):
            out += _flat_names(value, f"{prefix}{key}.")
        else:
            out.append(prefix + key)
    return out
