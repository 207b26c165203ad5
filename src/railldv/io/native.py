"""Read and validate canonical recordings (HDF5, format version 1).

Reading checks the whole file and reports every problem at once, naming the
file and the field; with ``lazy=True`` sampled channels stay on disk behind
:class:`~railldv.io.hdf5.LazyDataset` views.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from railldv.errors import RecordingError
from railldv.io.hdf5 import LazyDataset
from railldv.io.storage import storage_problem
from railldv.recording import (
    ACCELERATION_UNITS,
    ANGLE_UNITS,
    FORCE_UNITS,
    FORMAT_NAME,
    FORMAT_VERSION,
    LEVEL_UNITS,
    MAX_EVENTS,
    TIME_UNITS,
    VELOCITY_UNITS,
    Channel,
    Encoder,
    EncoderGeometry,
    Recording,
    TrackGeometry,
    Trackside,
    channel_problems,
    name_implies_units,
    recording_problems,
    times_problems,
)


class _Reader:
    """Collects every problem while reading one file."""

    def __init__(self, f: h5py.File, path: Path, lazy: bool) -> None:
        self.f, self.path, self.lazy = f, path, lazy
        self.problems: list[str] = []
        self.file_size = path.stat().st_size

    def fail(self, message: str) -> None:
        self.problems.append(message)

    def attr(self, obj: str, key: str, *, required: bool = True) -> Any:
        node = self.f.get(obj)
        if node is None or key not in node.attrs:
            if required and node is not None:
                self.fail(f"{obj}: attribute {key!r} is missing")
            return None
        try:
            return _value(node.attrs[key])
        except UnicodeDecodeError as exc:
            self.fail(f"{obj}: attribute {key} is not valid UTF-8 text ({exc.reason} at byte "
                      f"{exc.start}); rewrite it as text or re-import the recording")
            return None

    def number(self, obj: str, key: str, *, positive: bool, required: bool = True) -> Any:
        value = self.attr(obj, key, required=required)
        if value is None:
            return None
        try:
            out = float(value)
        except (TypeError, ValueError):
            out = math.nan
        if not math.isfinite(out) or (positive and out <= 0):
            need = "finite and > 0" if positive else "finite"
            self.fail(f"{obj}: attribute {key} must be {need}, got {value!r}")
            return None
        return out

    def dataset(self, name: str, *, required: bool = True) -> h5py.Dataset | None:
        node = self.f.get(name)
        if node is None:
            if required:
                self.fail(f"{name}: dataset is missing")
            return None
        if not isinstance(node, h5py.Dataset):
            self.fail(f"{name}: must be a dataset, found a group")
            return None
        problem = storage_problem(node, self.file_size)
        if problem is not None:  # missing chunks would read as zeros: never use them
            self.fail(problem)
            return None
        return node

    def units(self, ds: h5py.Dataset, expected: str) -> None:
        known = len(self.problems)
        got = self.attr(ds.name, "units", required=False)
        if got is None and name_implies_units(ds.name, expected):
            return  # format v1 minimum: "*_s" / "*_m" / "*_rad" names fix the unit
        if got != expected and len(self.problems) == known:  # else: reported as not text
            shown = "missing" if got is None else repr(got)
            self.fail(f"{ds.name}: units attribute is {shown}; must be {expected!r}")

    def times(self, name: str) -> np.ndarray | None:
        ds = self.dataset(name)
        if ds is None:
            return None
        self.units(ds, TIME_UNITS)
        if ds.ndim != 1 or ds.shape[0] > MAX_EVENTS:
            self.fail(f"{name}: shape {ds.shape} must be (n,) with n <= {MAX_EVENTS}")
            return None
        values = self.read_all(ds)
        if values is not None:
            self.problems += times_problems(name, values, 2)
        return values

    def read_all(self, ds: h5py.Dataset) -> np.ndarray | None:
        try:
            return np.asarray(ds[()])
        except (OSError, TypeError) as exc:
            self.fail(f"{ds.name}: cannot read data, file truncated or corrupt ({exc})")
            return None

    def channel(self, name: str, units: str, ndim: int, *, required: bool) -> Channel | None:
        ds = self.dataset(name, required=required)
        if ds is None:
            return None
        self.units(ds, units)
        fs = self.number(name, "fs_hz", positive=True)
        t0 = self.number(name, "t0_s", positive=False, required=False)
        if fs is None:
            return None
        if self.lazy:
            data: Any = LazyDataset(self.path, ds.name, ds.shape, ds.dtype)
        else:
            data = self.read_all(ds)
            if data is None:
                return None
        # A wrong units attribute is reported above; the object carries the canonical one.
        channel = Channel(data, fs, units, 0.0 if t0 is None else t0)
        self.problems += channel_problems(name, channel, units, ndim)
        return channel


def read_recording(path: str | os.PathLike, *, lazy: bool = True,
                   check_samples: bool = False) -> Recording:
    """Read and validate a canonical recording.

    Parameters
    ----------
    path
        The ``.h5`` file.
    lazy
        True (default): sampled channels are :class:`LazyDataset` views read on
        demand (``rec.ldv_velocity.read(start, stop)``); False: read into memory.
    check_samples
        Also stream through every sampled channel and reject NaN/inf samples
        (files written by :func:`write_recording` never hold any; this is for
        files written by other tools). Costs one pass over the data.

    Raises
    ------
    RecordingError
        The file is missing, not HDF5, truncated or corrupt, or breaks the format;
        the message names the file and lists every problem by field.
    """
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: no such recording file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise RecordingError(f"{path}: not a readable HDF5 file (truncated or corrupt?): "
                             f"{exc}") from exc
    with f:
        reader = _Reader(f, path, lazy)
        rec = _parse(reader)
    if rec is not None:
        reader.problems += recording_problems(rec)
        if check_samples and not reader.problems:
            reader.problems += _sample_problems(rec)
    if reader.problems or rec is None:
        unique = dict.fromkeys(reader.problems or ["incomplete file"])  # checks may repeat
        raise RecordingError(f"{path}: invalid railldv recording: " + "; ".join(unique))
    rec.source = str(path)
    return rec


def _sample_problems(rec: Recording) -> list[str]:
    problems = []
    for name, channel in rec.sampled_channels().items():
        for start, block in channel.iter_chunks():
            bad = np.flatnonzero(~np.isfinite(block).reshape(len(block), -1).all(axis=1))
            if bad.size:
                problems.append(f"{name}: non-finite sample (NaN/inf) at index "
                                f"{start + int(bad[0])}")
                break
    return problems


def _parse(r: _Reader) -> Recording | None:
    fmt = r.attr("/", "format")
    if fmt is None:
        return None
    if fmt != FORMAT_NAME:
        r.fail(f"/: attribute format is {fmt!r}; this is not a {FORMAT_NAME} file")
        return None
    version = r.attr("/", "format_version")
    if version is not None and version != FORMAT_VERSION:
        r.fail(f"/: format_version {version!r} is not supported (this railldv reads "
               f"version {FORMAT_VERSION})")
        return None
    rec_id = r.attr("/", "recording_id")
    velocity = r.channel("/ldv/velocity", VELOCITY_UNITS, 1, required=True)
    spacing = r.number("/track", "sleeper_spacing_m", positive=True)
    width = r.number("/track", "sleeper_width_m", positive=True)
    if "track" not in r.f:
        r.fail("/track: group is missing")
    camera = "camera" in r.f  # without it: camera-free, sleepers found in the LDV signal
    sleepers = r.times("/camera/sleeper_times_s") if camera else None
    cam_refs = r.times("/camera/reference_times_s") if camera else None
    ldv_refs = (r.times("/ldv/reference_times_s")
                if camera or "/ldv/reference_times_s" in r.f else None)
    chainage_start = r.number("/track", "chainage_start_m", positive=False, required=False)
    direction = r.attr("/track", "direction", required=False)
    chainage = _parse_chainage(r) if camera else None
    body = r.channel("/ldv/body_acceleration", ACCELERATION_UNITS, 2, required=False)
    level = r.channel("/ldv/signal_level", LEVEL_UNITS, 1, required=False)
    force = r.channel("/train/contact_force_n", FORCE_UNITS, 1, required=False)
    trackside = _parse_trackside(r)
    encoder = _parse_encoder(r)
    required = (rec_id, velocity, spacing, width,
                *((sleepers, cam_refs, ldv_refs) if camera else ()))
    if any(v is None for v in required):
        return None
    history = _history(r)
    truth, truth_attrs = _parse_truth(r)
    return Recording(
        recording_id=str(rec_id), ldv_velocity=velocity,
        track=TrackGeometry(spacing, width, chainage_start,
                            1 if direction is None else _int_or_raw(direction)),
        camera_sleeper_times_s=sleepers, sleeper_chainage_m=chainage,
        camera_reference_times_s=cam_refs, ldv_reference_times_s=ldv_refs,
        body_acceleration=body, trackside=trackside, encoder=encoder,
        camera_source=r.attr("/camera", "source", required=False) or "camera",
        metadata=_attrs(r, "/metadata"), truth=truth, truth_attrs=truth_attrs,
        history=history, signal_level=level, contact_force=force,
    )


def _int_or_raw(value: Any) -> Any:
    """An integral number as int (so +1/-1 compare), anything else unchanged (then reported)."""
    try:
        return int(value) if float(value) == int(value) else value
    except (TypeError, ValueError, OverflowError):
        return value


def _parse_chainage(r: _Reader) -> np.ndarray | None:
    ds = r.dataset("/camera/sleeper_chainage_m", required=False)
    if ds is None:
        return None
    r.units(ds, "m")
    if ds.ndim != 1 or ds.shape[0] > MAX_EVENTS:
        r.fail(f"{ds.name}: shape {ds.shape} must be (n,) with n <= {MAX_EVENTS}")
        return None
    return r.read_all(ds)


def _parse_trackside(r: _Reader) -> Trackside | None:
    if "trackside" not in r.f:
        return None
    acc = r.channel("/trackside/acceleration", ACCELERATION_UNITS, 2, required=True)
    idx_ds = r.dataset("/trackside/sleeper_indices")
    idx = None if idx_ds is None else r.read_all(idx_ds)
    return None if acc is None or idx is None else Trackside(acc, idx)


def _parse_encoder(r: _Reader) -> Encoder | None:
    if "encoder" not in r.f:
        return None
    angle = r.channel("/encoder/angle_rad", ANGLE_UNITS, 1, required=True)
    radius = r.number("/encoder", "radius_m", positive=True)
    offset = r.number("/encoder", "laser_offset_m", positive=False, required=False)
    first = r.number("/encoder", "first_sleeper_centre_m", positive=False, required=False)
    if angle is None or radius is None:
        return None
    return Encoder(angle, EncoderGeometry(radius, offset or 0.0, first or 0.0))


def _parse_truth(r: _Reader) -> tuple[dict[str, Any], dict[str, Any]]:
    group = r.f.get("truth")
    if not isinstance(group, h5py.Group):
        return {}, {}
    data: dict[str, Any] = {}
    for key, node in group.items():
        ds = r.dataset(node.name) if isinstance(node, h5py.Dataset) else None
        if ds is not None:
            data[key] = (LazyDataset(r.path, ds.name, ds.shape, ds.dtype)
                         if r.lazy and ds.ndim else r.read_all(ds))
    return data, _attrs(r, "/truth")


def _attrs(r: _Reader, name: str) -> dict[str, Any]:
    node = r.f.get(name)
    return {} if node is None else {key: r.attr(name, key) for key in node.attrs}


def _value(value: Any) -> Any:
    """An attribute as Python: text decoded (UTF-8, strictly), NumPy scalars unwrapped."""
    if isinstance(value, bytes):
        return value.decode()
    return value.item() if isinstance(value, np.generic) else value


def _history(r: _Reader) -> list[Any]:
    text = r.attr("/", "history_json", required=False)
    try:
        history = json.loads(text or "[]")
    except (TypeError, ValueError):
        history = None
    if not isinstance(history, list):
        r.fail("/: attribute history_json is not a JSON list; rewrite it (or delete it) "
               "or re-import the recording")
        return []
    return history


def recording_kind(path: str | os.PathLike) -> str | None:
    """``"lab"`` (encoder), ``"field"`` (camera) for a canonical recording, else None.

    Reads attributes only: what ``railldv separate`` needs to choose its default preset.
    """
    from railldv.io.hdf5 import Hdf5File

    with Hdf5File(path) as f:
        if f.attrs("/").get("format") != FORMAT_NAME:
            return None
        try:
            source = f.attrs("/camera").get("source", "camera")
        except RecordingError:  # no /camera group: not processable, but a field layout
            source = "camera"
    return "lab" if source == "encoder" else "field"
