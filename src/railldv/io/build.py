"""Turn a source file plus an import mapping into a canonical :class:`Recording`.

:func:`mapped_recording` opens the sources and yields a recording whose sampled
channels are lazy, scaled views of the source (TDMS and MAT v7.3 are read
slice by slice), so :func:`convert_recording` streams a long recording to HDF5
without holding it in memory. :func:`import_recording` returns it in memory.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from railldv.errors import RecordingError
from railldv.io.base import Source
from railldv.io.hdf5 import write_recording
from railldv.io.mapping import (
    ACCELERATION_FACTORS,
    ANGLE_FACTORS,
    TIME_FACTORS,
    VELOCITY_FACTORS,
    ImportMapping,
    load_mapping,
)
from railldv.io.registry import format_of, reader_for
from railldv.provenance import history_entry
from railldv.recording import (
    ACCELERATION_UNITS,
    ANGLE_UNITS,
    LEVEL_UNITS,
    VELOCITY_UNITS,
    Channel,
    Encoder,
    EncoderGeometry,
    Recording,
    TrackGeometry,
    Trackside,
    sleeper_times_from_encoder,
)

_BLOCK = 1_000_000


class _ScaledView:
    """Columns of one or more source channels, times a factor, as float64 (lazy)."""

    def __init__(self, bases: list[Any], factor: float) -> None:
        self._bases = bases
        self._factor = factor
        n = bases[0].shape[0]
        cols = sum(1 if len(b.shape) == 1 else b.shape[1] for b in bases)
        self._single = len(bases) == 1 and len(bases[0].shape) == 1
        self.shape = (n,) if self._single else (n, cols)
        self.dtype = np.dtype(np.float64)

    def __getitem__(self, key: Any) -> np.ndarray:
        if self._single:
            return np.asarray(self._bases[0][key], np.float64) * self._factor
        parts = [np.asarray(b[key], np.float64) for b in self._bases]
        return np.column_stack(parts) * self._factor


class _Sources:
    """The main source and any other files the mapping names, opened once each."""

    def __init__(self, main: Path, mapping: ImportMapping, stack: contextlib.ExitStack):
        self.main, self.mapping, self.stack = main, mapping, stack
        self._open: dict[Path, Source] = {}

    def get(self, file: str | None) -> Source:
        path = self.main if file is None else (self.main.parent / file)
        if path not in self._open:
            fmt = self.mapping.format if file is None else None
            source = open_source(path, fmt, self.mapping)
            self.stack.callback(source.close)
            self._open[path] = source
        return self._open[path]


def open_source(path: Path, fmt: str | None, mapping: ImportMapping) -> Source:
    """Open ``path`` with the registered reader of format ``fmt``, else of its extension."""
    return reader_for(path, fmt).open(path, mapping)


def _times(source: Source, name: str, factor: float, field: str) -> np.ndarray:
    values = source.channel(name, field)
    if len(values.shape) != 1:
        raise RecordingError(f"{source.path}: {field}: channel {name!r} must be 1-D")
    return np.asarray(values[:], np.float64) * factor


def rate_from_time(source: Source, name: str, factor: float, field: str) -> tuple[float, float]:
    """(fs_hz, t0_s) from a time channel, or from a one-value channel holding the rate.

    A time channel must be uniform: every time within half a sample of
    ``t0 + i * dt``, with ``dt`` from the first and last times (this tolerates
    rounded text columns and rejects gaps and jumps).
    """
    times = source.channel(name, field)
    n = times.shape[0]
    if n == 1:
        rate = float(np.asarray(times[:]).ravel()[0])
        if not rate > 0 or not np.isfinite(rate):
            raise RecordingError(f"{source.path}: {field}: fs_from {name!r} holds {rate!r}, "
                                 "not a sampling rate > 0 Hz")
        return rate, 0.0
    t0 = float(np.asarray(times[0:1])[0]) * factor
    t_end = float(np.asarray(times[n - 1:n])[0]) * factor
    step = (t_end - t0) / (n - 1)
    if not (np.isfinite(step) and step > 0):
        raise RecordingError(f"{source.path}: {field}: time channel {name!r} does not "
                             "increase; cannot derive a sampling rate")
    for start in range(0, n, _BLOCK):
        block = np.asarray(times[start:min(start + _BLOCK, n)], np.float64) * factor
        ideal = t0 + np.arange(start, start + len(block)) * step
        worst = float(np.max(np.abs(block - ideal))) if block.size else 0.0
        if not worst <= 0.5 * step:
            at = start + int(np.argmax(np.abs(block - ideal)))
            raise RecordingError(
                f"{source.path}: {field}: time channel {name!r} is not uniformly sampled "
                f"(sample {at} is {worst / step:.2f} samples from a uniform grid; gap or "
                "jump?); cut the source or give fs_hz"
            )
    return 1.0 / step, t0


def _sampled(sources: _Sources, section: Any, names: list[str], factor: float,
             units: str, field: str) -> Channel:
    source = sources.get(section.file)
    bases = [source.channel(name, field) for name in names]
    lengths = {b.shape[0] for b in bases}
    if len(lengths) != 1:
        raise RecordingError(f"{source.path}: {field}: channels {names} have different "
                             f"lengths {sorted(lengths)}")
    if section.fs_hz is not None:
        fs, t0 = float(section.fs_hz), 0.0
    elif section.fs_from is not None:
        fs, t0 = rate_from_time(source, section.fs_from, TIME_FACTORS[section.time_units],
                                f"{field.split('.')[0]}.fs_from")
    else:
        fs, t0 = source.rate_hint(names[0])
        if fs is None:
            raise RecordingError(f"{source.path}: {field}: no sampling rate; give fs_hz or "
                                 f"fs_from in the mapping (the file stores none for "
                                 f"{names[0]!r})")
    return Channel(_ScaledView(bases, section.scale * factor), fs, units, t0)


@contextlib.contextmanager
def mapped_recording(src: str | os.PathLike, mapping: ImportMapping | str | os.PathLike, *,
                     recording_id: str | None = None) -> Iterator[Recording]:
    """Open ``src`` and yield it as a :class:`Recording` of lazy views; close on exit."""
    src = Path(src)
    if not isinstance(mapping, ImportMapping):
        mapping = load_mapping(mapping)
    fmt = format_of(src, mapping.format)
    with contextlib.ExitStack() as stack:
        sources = _Sources(src, mapping, stack)
        yield _build(src, fmt, mapping, sources, recording_id)


def _sleeper_times(m: ImportMapping, sources: _Sources, encoder: Encoder | None,
                   track: TrackGeometry) -> tuple[np.ndarray | None, ...]:
    """Camera sleeper times, camera and LDV reference times (None: not in the mapping)."""
    ldv_refs = None
    if m.ldv.reference_times is not None:
        ldv_refs = _times(sources.get(m.ldv.reference_file or m.ldv.file), m.ldv.reference_times,
                          TIME_FACTORS[m.ldv.reference_units], "ldv.reference_times")
    if m.camera is None:  # camera-free
        return None, None, ldv_refs
    if m.camera.from_encoder:
        assert encoder is not None
        sleepers, _ = sleeper_times_from_encoder(encoder.angle, encoder.geometry,
                                                 track.sleeper_spacing_m)
        # One clock: the first and last sleepers serve as references (offset 0, drift 0).
        refs = sleepers[[0, -1]] if len(sleepers) >= 2 else sleepers
        return sleepers, refs, refs
    cam = sources.get(m.camera.file)
    factor = TIME_FACTORS[m.camera.units]
    return (_times(cam, m.camera.sleeper_times, factor, "camera.sleeper_times"),
            _times(cam, m.camera.reference_times, factor, "camera.reference_times"), ldv_refs)


def _signal_level(sources: _Sources, m: ImportMapping, velocity: Channel) -> Channel | None:
    """``ldv.signal_level`` on the velocity's samples (same file, rate and start)."""
    if m.ldv.signal_level is None:
        return None
    base = sources.get(m.ldv.file).channel(m.ldv.signal_level, "ldv.signal_level")
    return Channel(_ScaledView([base], m.ldv.signal_level_scale), velocity.fs_hz,
                   LEVEL_UNITS, velocity.t0_s)


def _build(src: Path, fmt: str, m: ImportMapping, sources: _Sources,
           recording_id: str | None) -> Recording:
    track = TrackGeometry(m.track.sleeper_spacing_m, m.track.sleeper_width_m,
                          m.track.chainage_start_m, m.track.direction)
    velocity = _sampled(sources, m.ldv, [m.ldv.velocity], VELOCITY_FACTORS[m.ldv.units],
                        VELOCITY_UNITS, "ldv.velocity")
    encoder = None
    if m.encoder is not None:
        angle = _sampled(sources, m.encoder, [m.encoder.angle], ANGLE_FACTORS[m.encoder.units],
                         ANGLE_UNITS, "encoder.angle")
        encoder = Encoder(angle, EncoderGeometry(m.encoder.radius_m, m.encoder.laser_offset_m,
                                                 m.encoder.first_sleeper_centre_m))
    sleepers, cam_refs, ldv_refs = _sleeper_times(m, sources, encoder, track)
    body = None
    if m.body_acceleration is not None:
        body = _sampled(sources, m.body_acceleration, m.body_acceleration.channels,
                        ACCELERATION_FACTORS[m.body_acceleration.units], ACCELERATION_UNITS,
                        "body_acceleration")
    trackside = None
    if m.trackside is not None:
        acc = _sampled(sources, m.trackside, m.trackside.channels,
                       ACCELERATION_FACTORS[m.trackside.units], ACCELERATION_UNITS,
                       "trackside")
        if acc.data.shape[1] != len(m.trackside.sleeper_indices):
            raise RecordingError(
                f"trackside: {acc.data.shape[1]} accelerometer column(s) but "
                f"{len(m.trackside.sleeper_indices)} sleeper_indices; give one index per column"
            )
        trackside = Trackside(acc, np.asarray(m.trackside.sleeper_indices, np.int64))
    chainage = None
    if m.camera is not None and m.camera.sleeper_chainage is not None:
        chainage = _times(sources.get(m.camera.file), m.camera.sleeper_chainage, 1.0,
                          "camera.sleeper_chainage")
    rec_id = recording_id or m.recording_id or src.stem
    return Recording(
        recording_id=rec_id, ldv_velocity=velocity, track=track,
        camera_sleeper_times_s=sleepers, camera_reference_times_s=cam_refs,
        ldv_reference_times_s=ldv_refs, body_acceleration=body, trackside=trackside,
        encoder=encoder,
        camera_source="encoder" if m.camera is not None and m.camera.from_encoder else "camera",
        sleeper_chainage_m=chainage, signal_level=_signal_level(sources, m, velocity),
        metadata={**m.metadata, "source_file": src.name, "source_format": fmt},
        history=[history_entry("import", source=str(src), format=fmt,
                               mapping=m.model_dump(exclude_none=True))],
        source=str(src),
    )


def import_recording(src: str | os.PathLike, mapping: ImportMapping | str | os.PathLike, *,
                     recording_id: str | None = None) -> Recording:
    """Read ``src`` through ``mapping`` into an in-memory :class:`Recording` (not validated;
    :func:`railldv.io.write_recording` validates)."""
    with mapped_recording(src, mapping, recording_id=recording_id) as rec:
        for channel in rec.sampled_channels().values():
            channel.data = np.asarray(channel.data[0:channel.n_samples])
        return rec


def convert_recording(src: str | os.PathLike, mapping: ImportMapping | str | os.PathLike,
                      out: str | os.PathLike, *, overwrite: bool = False,
                      recording_id: str | None = None,
                      compression: str | None = None) -> Recording:
    """Import ``src`` and write it to ``out`` (atomic, streamed); return the lazy re-read."""
    with mapped_recording(src, mapping, recording_id=recording_id) as rec:
        write_recording(out, rec, overwrite=overwrite, compression=compression)
    from railldv.io.native import read_recording

    return read_recording(out)
