"""The HDF5 access layer: every HDF5 file railldv reads or writes goes through ``railldv.io``.

- Any HDF5 file: :class:`Hdf5File` (one file held open for repeated reads, errors that
  name the file and the dataset), :func:`read_attrs`, :func:`read_signal_dataset` (one
  1-D signal), :func:`write_datasets` (whole arrays plus attributes, atomically).
- Canonical recordings (format version 1): :func:`write_recording` is atomic (temporary
  file, then rename) and streams sampled channels in chunks, so a source larger than
  memory can be converted; :class:`LazyDataset` and :func:`read_ldv_chunk` read
  stretches of a channel without the rest; validated reading is
  :func:`railldv.io.native.read_recording`.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from railldv.errors import InvalidParameterError, RecordingError
from railldv.fileio import atomic_path
from railldv.io.destination import writing
from railldv.io.storage import storage_problem
from railldv.provenance import history_entry
from railldv.recording import (
    FORMAT_NAME,
    FORMAT_VERSION,
    SAMPLE_CHUNK_ROWS,
    TIME_UNITS,
    Channel,
    Recording,
    recording_problems,
)


class _Sliced:
    """What a channel's sample view offers beside slicing: ``ndim`` and ``len`` from its
    ``shape``."""

    shape: tuple[int, ...]

    @property
    def ndim(self) -> int:
        return len(self.shape)

    def __len__(self) -> int:
        return self.shape[0]


class LazyDataset(_Sliced):
    """Read-on-demand view of one HDF5 dataset.

    The file is opened for each read and closed again, so the view holds no
    handle, pickles to worker processes, and reads only the slices asked for.
    """

    def __init__(self, path: str | os.PathLike, name: str, shape: tuple[int, ...],
                 dtype: np.dtype) -> None:
        self.path = Path(path)
        self.name = name
        self.shape = tuple(shape)
        self.dtype = np.dtype(dtype)

    def __getitem__(self, key: Any) -> np.ndarray:
        try:
            # No chunk cache: each read opens the file anew, so a chunk is read once and a
            # cache only adds a copy (a third of the time of a whole-channel read).
            with h5py.File(self.path, "r", rdcc_nbytes=0) as f:
                return np.asarray(f[self.name][key])
        except OSError as exc:
            raise RecordingError(f"{self.path}: {self.name}: cannot read samples ({exc})") from exc

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        out = self[()]
        return out if dtype is None else out.astype(dtype)

    def __repr__(self) -> str:
        return f"LazyDataset({str(self.path)!r}, {self.name!r}, shape={self.shape})"


class _HeldDataset(_Sliced):
    """A dataset of a file held open by :func:`held_open`: slices read on demand, read
    failures a :class:`RecordingError` naming the file, like :class:`LazyDataset`."""

    def __init__(self, dataset: h5py.Dataset, path: Path) -> None:
        self._dataset = dataset
        self.path = path
        self.shape = tuple(dataset.shape)
        self.dtype = dataset.dtype

    def __getitem__(self, key: Any) -> np.ndarray:
        try:
            return np.asarray(self._dataset[key])
        except OSError as exc:
            raise RecordingError(f"{self.path}: {self._dataset.name}: cannot read samples "
                                 f"({exc})") from exc


@contextlib.contextmanager
def held_open(data: Any) -> Iterator[Any]:
    """``data`` ready for many small reads: a :class:`LazyDataset` becomes its dataset in
    a file opened once for the block (a LazyDataset opens the file for every slice, which
    cost more than the reads themselves for per-sleeper stretches: 1 750 opens, about
    1.5 s, of a 580-sleeper recording's passage features); anything else as it is."""
    if not isinstance(data, LazyDataset):
        yield data
        return
    with Hdf5File(data.path) as f:
        yield _HeldDataset(f.dataset(data.name), data.path)


# ----------------------------------------------------------------------------- any file
def _decode(value: Any) -> Any:
    return value.decode() if isinstance(value, bytes) else value


def _shown(names: list[str]) -> str:
    return ", ".join(repr(n) for n in names[:30]) + (" ..." if len(names) > 30 else "") or "none"


class Hdf5File:
    """An HDF5 file open for reading; every failure is a :class:`RecordingError` naming it.

    For repeated reads from one file (a task's spans, a reader plugin): :meth:`dataset`
    returns the dataset itself, which reads only the slices asked for. Use as a context
    manager, or call :meth:`close`.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise RecordingError(f"{self.path}: no such file")
        try:
            self._file = h5py.File(self.path, "r")
        except (OSError, ValueError) as exc:
            raise RecordingError(f"{self.path}: not a readable HDF5 file ({exc})") from None
        self._complete: set[str] = set()

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> Hdf5File:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __contains__(self, name: str) -> bool:
        return isinstance(self._file.get(name), h5py.Dataset)

    def dataset_names(self) -> list[str]:
        """Every dataset's path (``"ldv/velocity"``), in the file's order."""
        out: list[str] = []
        self._file.visititems(lambda n, obj: out.append(n)
                              if isinstance(obj, h5py.Dataset) else None)
        return out

    def dataset(self, name: str) -> h5py.Dataset:
        """The dataset ``name`` (sliceable, ``shape``, ``dtype``), read on demand."""
        node = self._file.get(name)
        if not isinstance(node, h5py.Dataset):
            raise RecordingError(f"{self.path}: no dataset {name!r}; the file has: "
                                 f"{_shown(self.dataset_names())}")
        if node.name not in self._complete:  # missing chunks would read as zeros
            problem = storage_problem(node)
            if problem is not None:
                raise RecordingError(f"{self.path}: {problem}")
            self._complete.add(node.name)
        return node

    def array(self, name: str, kinds: str = "fiu") -> np.ndarray:
        """All of dataset ``name``; it must be an array of one of the dtype ``kinds``."""
        data = self.dataset(name)[()]
        if not isinstance(data, np.ndarray) or data.dtype.kind not in kinds:
            raise RecordingError(f"{self.path}: dataset {name!r} is not a numeric array")
        return data

    def attrs(self, name: str = "/") -> dict[str, Any]:
        """The attributes of group or dataset ``name``; byte strings decoded to ``str``."""
        node = self._file.get(name)
        if node is None:
            raise RecordingError(f"{self.path}: no group or dataset {name!r}")
        out = {}
        for key in node.attrs:
            try:
                out[key] = _decode(node.attrs[key])
            except UnicodeDecodeError as exc:
                where = "" if name == "/" else f" of {name!r}"
                raise RecordingError(
                    f"{self.path}: attribute {key!r}{where} is not valid UTF-8 text "
                    f"({exc.reason} at byte {exc.start}); rewrite it as text or re-import "
                    "the file") from None
        return out

    def attr(self, key: str, name: str = "/") -> Any:
        """Attribute ``key`` of ``name`` (the root by default); missing: RecordingError."""
        attrs = self.attrs(name)
        if key not in attrs:
            where = "" if name == "/" else f" of {name!r}"
            raise RecordingError(f"{self.path}: missing attribute {key!r}{where}")
        return attrs[key]


def read_attrs(path: str | os.PathLike, name: str = "/") -> dict[str, Any]:
    """The attributes of ``name`` (the root by default) in the HDF5 file ``path``.

    Values are as stored, byte strings decoded to ``str``. Raises :class:`RecordingError`
    when the file is missing or not HDF5.
    """
    with Hdf5File(path) as f:
        return f.attrs(name)


def read_signal_dataset(path: str | os.PathLike, name: str) -> tuple[np.ndarray, dict[str, Any]]:
    """(samples as float64, attributes) of the 1-D real dataset ``name`` in ``path``."""
    with Hdf5File(path) as f:
        ds = f.dataset(name)
        if ds.ndim != 1 or ds.dtype.kind not in "biuf":
            raise RecordingError(f"{f.path}:{name} must be a 1-D real array, got shape "
                                 f"{ds.shape} dtype {ds.dtype}")
        return np.asarray(ds[()], dtype=np.float64), f.attrs(name)


def write_datasets(path: str | os.PathLike, datasets: Mapping[str, Any], *,
                   attrs: Mapping[str, Any] | None = None,
                   dataset_attrs: Mapping[str, Mapping[str, Any]] | None = None,
                   overwrite: bool = True) -> Path:
    """Write whole arrays to a new HDF5 file at ``path``, atomically; return the path.

    ``attrs`` go on the root group, first; then each dataset in the order given (a name
    with ``/`` creates its groups), each followed by its ``dataset_attrs``. The same call
    writes the same bytes. An existing ``path`` with ``overwrite=False`` raises
    :class:`~railldv.errors.StoreError` before anything is written.
    """
    unknown = sorted(set(dataset_attrs or {}) - set(datasets))
    if unknown:
        raise InvalidParameterError(f"dataset_attrs name datasets that are not written: "
                                    f"{unknown}; write them or drop their attributes")
    with (writing(path) as dest, atomic_path(dest, overwrite=overwrite) as tmp,
          h5py.File(tmp, "w") as f):
        for key, value in (attrs or {}).items():
            f.attrs[key] = value
        for name, data in datasets.items():
            ds = f.create_dataset(name, data=data)
            for key, value in (dataset_attrs or {}).get(name, {}).items():
                ds.attrs[key] = value
    return Path(path)


# ----------------------------------------------------------------------------- writing
def write_recording(path: str | os.PathLike, recording: Recording, *, overwrite: bool = True,
                    compression: str | None = None) -> Path:
    """Validate ``recording`` and write it to ``path`` atomically; return the path.

    Sampled channels are copied in blocks of :data:`SAMPLE_CHUNK_ROWS` rows into
    chunked datasets; a non-finite sample aborts the write (nothing is left at
    ``path``). ``compression`` is passed to h5py (``"gzip"``, ``"lzf"`` or None).

    Raises
    ------
    RecordingError
        The recording is invalid (every problem listed) or has a non-finite sample.
    StoreError
        ``path`` exists and ``overwrite`` is False, is a folder, or cannot be written
        (folder not creatable, read-only, disk full, name too long: the message says
        which); nothing is left at ``path`` or beside it.
    """
    problems = recording_problems(recording)
    if problems:
        raise RecordingError(f"{path}: cannot write recording: " + "; ".join(problems))
    with (writing(path) as dest, atomic_path(dest, overwrite=overwrite) as tmp,
          h5py.File(tmp, "w") as f):
        _write_root(f, recording)
        ldv = f.create_group("ldv")
        _write_channel(ldv, "velocity", recording.ldv_velocity, compression)
        if recording.ldv_reference_times_s is not None:
            _write_times(ldv, "reference_times_s", recording.ldv_reference_times_s)
        if recording.body_acceleration is not None:
            _write_channel(ldv, "body_acceleration", recording.body_acceleration, compression)
        if recording.signal_level is not None:
            _write_channel(ldv, "signal_level", recording.signal_level, compression)
        if recording.contact_force is not None:
            _write_channel(f.create_group("train"), "contact_force_n", recording.contact_force,
                           compression)
        track = f.create_group("track")
        track.attrs["sleeper_spacing_m"] = float(recording.track.sleeper_spacing_m)
        track.attrs["sleeper_width_m"] = float(recording.track.sleeper_width_m)
        if recording.track.chainage_start_m is not None:
            track.attrs["chainage_start_m"] = float(recording.track.chainage_start_m)
            track.attrs["direction"] = int(recording.track.direction)
        if recording.has_camera:
            camera = f.create_group("camera")
            camera.attrs["source"] = recording.camera_source
            _write_times(camera, "sleeper_times_s", recording.camera_sleeper_times_s)
            _write_times(camera, "reference_times_s", recording.camera_reference_times_s)
            if recording.sleeper_chainage_m is not None:
                ds = camera.create_dataset(
                    "sleeper_chainage_m", data=np.asarray(recording.sleeper_chainage_m, np.float64))
                ds.attrs["units"] = "m"
        if recording.trackside is not None:
            side = f.create_group("trackside")
            _write_channel(side, "acceleration", recording.trackside.acceleration, compression)
            side.create_dataset("sleeper_indices",
                                data=np.asarray(recording.trackside.sleeper_indices, np.int64))
        if recording.encoder is not None:
            enc = f.create_group("encoder")
            _write_channel(enc, "angle_rad", recording.encoder.angle, compression)
            for key, value in vars(recording.encoder.geometry).items():
                enc.attrs[key] = float(value)
        meta = f.create_group("metadata")
        for key, value in recording.metadata.items():
            meta.attrs[key] = value
        if recording.truth or recording.truth_attrs:
            truth = f.create_group("truth")
            for key, value in recording.truth_attrs.items():
                truth.attrs[key] = value
            for key, value in recording.truth.items():
                truth.create_dataset(key, data=np.asarray(value))
    return Path(path)


def _write_root(f: h5py.File, rec: Recording) -> None:
    f.attrs["format"] = FORMAT_NAME
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["recording_id"] = rec.recording_id
    history = [*rec.history, history_entry("write_recording", recording_id=rec.recording_id)]
    f.attrs["history_json"] = json.dumps(history)


def _write_times(group: h5py.Group, name: str, times: Any) -> None:
    ds = group.create_dataset(name, data=np.asarray(times, np.float64))
    ds.attrs["units"] = TIME_UNITS


def _write_channel(group: h5py.Group, name: str, channel: Channel,
                   compression: str | None) -> None:
    shape = tuple(channel.data.shape)
    dtype = np.dtype(channel.data.dtype)
    rows = min(SAMPLE_CHUNK_ROWS, shape[0])
    ds = group.create_dataset(name, shape=shape, dtype=dtype, chunks=(rows, *shape[1:]),
                              compression=compression)
    ds.attrs["units"] = channel.units
    ds.attrs["fs_hz"] = float(channel.fs_hz)
    ds.attrs["t0_s"] = float(channel.t0_s)
    for start, block in _source_blocks(group.name, name, channel):
        bad = np.flatnonzero(~np.isfinite(block).reshape(len(block), -1).all(axis=1))
        if bad.size:
            raise RecordingError(f"{group.name}/{name}: non-finite sample (NaN/inf) at index "
                                 f"{start + int(bad[0])}; clean or cut the source first")
        ds[start:start + len(block)] = block


def _source_blocks(group: str, name: str, channel: Channel) -> Iterator[tuple[int, np.ndarray]]:
    """The channel's blocks; a failing source read is a RecordingError, not a write error."""
    n = channel.n_samples
    for start in range(0, n, SAMPLE_CHUNK_ROWS):
        try:
            block = channel.read(start, min(start + SAMPLE_CHUNK_ROWS, n))
        except OSError as exc:
            raise RecordingError(f"{group}/{name}: cannot read the source samples from "
                                 f"index {start} ({exc}); check the source file") from exc
        yield start, block


def read_ldv_chunk(path: str | os.PathLike, start: int, stop: int) -> np.ndarray:
    """LDV velocity samples ``start:stop`` [m/s] from a recording, without reading the rest.

    Only the root ``format`` attribute and the dataset are checked; call
    :func:`read_recording` once first to validate the whole file.
    """
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") not in (FORMAT_NAME, FORMAT_NAME.encode()):
                raise RecordingError(f"{path}: not a {FORMAT_NAME} file")
            ds = f.get("ldv/velocity")
            if not isinstance(ds, h5py.Dataset):
                raise RecordingError(f"{path}: /ldv/velocity: dataset is missing")
            if not 0 <= start <= stop <= ds.shape[0]:
                raise RecordingError(f"{path}: /ldv/velocity: samples {start}:{stop} outside "
                                     f"0:{ds.shape[0]}")
            return np.asarray(ds[start:stop])
    except OSError as exc:
        raise RecordingError(f"{path}: cannot read /ldv/velocity ({exc})") from exc
