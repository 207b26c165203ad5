"""The canonical railldv recording, format version 1: names, units and in-memory objects.

A recording is one HDF5 file (see ``docs/recording-format.md``). This module
defines what it holds, as thin dataclasses, and :func:`recording_problems`, the
checks every recording must pass whether it was just imported or read back.
Writing is in :mod:`railldv.io.hdf5`, validated reading in
:mod:`railldv.io.native`.

Two clocks appear in a field recording: the LDV data acquisition clock (every
sampled channel, ``/ldv/reference_times_s``) and the camera clock
(``/camera/*``). :mod:`railldv.processing.sync` maps one to the other.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from railldv.errors import RecordingError

FORMAT_NAME = "railldv-recording"
FORMAT_VERSION = 1

VELOCITY_UNITS = "m/s"
ACCELERATION_UNITS = "m/s^2"
TIME_UNITS = "s"
ANGLE_UNITS = "rad"
#: ``/ldv/signal_level``: the detector's signal strength relative to its full scale.
LEVEL_UNITS = "1"
#: ``/train/contact_force_n``: a force proxy (the wheel-rail contact force).
FORCE_UNITS = "N"

#: Rows per HDF5 chunk of a sampled channel (0.66 s at 100 kHz): the unit of lazy reads.
SAMPLE_CHUNK_ROWS = 65536
#: Largest event list (sleeper or reference times) read eagerly; more is a corrupt file.
MAX_EVENTS = 10_000_000
#: Largest declared sampled channel (1e11 samples, ~12 days at 100 kHz).
MAX_SAMPLES = 100_000_000_000

MetadataValue = str | int | float | bool

#: Name suffixes that fix a dataset's unit (``/camera/sleeper_times_s``): such a dataset
#: may omit its ``units`` attribute (the format v1 minimum); a present one must agree.
UNIT_SUFFIXES = {"_s": TIME_UNITS, "_m": "m", "_rad": ANGLE_UNITS}


def name_implies_units(name: str, units: str) -> bool:
    """True when the dataset name ``name`` ends in a suffix that fixes ``units``."""
    return any(name.endswith(suffix) and unit == units
               for suffix, unit in UNIT_SUFFIXES.items())


@dataclass(eq=False)
class Channel:
    """A uniformly sampled channel: sample ``i`` is at ``t0_s + i / fs_hz`` (its own clock).

    ``data`` has shape (n,) or (n, k) and is a numpy array or any array-like that
    supports ``shape``, ``dtype`` and slicing (e.g. the lazy HDF5 view returned by
    :func:`railldv.io.read_recording`), so it need not fit in memory.
    """

    data: Any
    fs_hz: float
    units: str
    t0_s: float = 0.0

    @property
    def n_samples(self) -> int:
        """Number of samples (rows)."""
        return int(self.data.shape[0])

    @property
    def duration_s(self) -> float:
        """n / fs [s]."""
        return self.n_samples / self.fs_hz

    @property
    def end_s(self) -> float:
        """Time just after the last sample, t0 + n / fs [s]."""
        return self.t0_s + self.duration_s

    def times_s(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Times of samples ``start:stop`` [s]."""
        stop = self.n_samples if stop is None else stop
        return self.t0_s + np.arange(start, stop) / self.fs_hz

    def read(self, start: int, stop: int) -> np.ndarray:
        """Samples ``start:stop`` as a numpy array (only these are read from disk)."""
        if not 0 <= start <= stop <= self.n_samples:
            raise IndexError(
                f"samples {start}:{stop} outside the channel (0:{self.n_samples})"
            )
        return np.asarray(self.data[start:stop])

    def iter_chunks(self, rows: int = SAMPLE_CHUNK_ROWS) -> Iterator[tuple[int, np.ndarray]]:
        """Yield ``(start, samples)`` blocks of at most ``rows`` samples."""
        for start in range(0, self.n_samples, rows):
            yield start, self.read(start, min(start + rows, self.n_samples))


@dataclass(frozen=True)
class TrackGeometry:
    """Track seen by the laser: sleeper spacing d_s and width d [m].

    Optionally where the run lies on the line: the chainage of the first sleeper
    ``chainage_start_m`` and ``direction`` (+1: chainage grows along the run, -1: falls).
    """

    sleeper_spacing_m: float
    sleeper_width_m: float
    chainage_start_m: float | None = None
    direction: int = 1


@dataclass(frozen=True)
class EncoderGeometry:
    """V-Track rig geometry that turns the beam angle into positions along the track.

    Contact point position along the (ring) track: ``radius_m * angle_rad``; the
    laser spot is ``laser_offset_m`` (Delta x, Eq. 6) ahead of it; sleeper ``k``
    is centred at ``first_sleeper_centre_m + k * sleeper_spacing_m``.
    """

    radius_m: float
    laser_offset_m: float = 0.0
    first_sleeper_centre_m: float = 0.0


@dataclass(eq=False)
class Trackside:
    """Trackside accelerometers: column ``j`` is on sleeper ``sleeper_indices[j]``."""

    acceleration: Channel
    sleeper_indices: np.ndarray


@dataclass(eq=False)
class Encoder:
    """V-Track beam angle (unwrapped, LDV clock) and the rig geometry."""

    angle: Channel
    geometry: EncoderGeometry


@dataclass(eq=False)
class Recording:
    """One measurement run in the canonical form.

    ``camera_sleeper_times_s`` are camera-clock times at which the laser spot is
    at the centre of successive sleepers; ``camera_reference_times_s`` and
    ``ldv_reference_times_s`` are the same reference objects (joints,
    crossings) in the camera and LDV clocks.

    A recording without a camera (no ``/camera`` group) has
    ``camera_sleeper_times_s`` and ``camera_reference_times_s`` None (and may have
    no LDV reference times either): processing then finds the sleeper passages
    from the LDV channel itself (:mod:`railldv.processing.passages`), helped by
    ``signal_level`` (``/ldv/signal_level``, the detector's signal strength) where
    present.

    ``contact_force`` (``/train/contact_force_n``, optional) is the wheel-rail contact
    force [N] on the LDV's samples (a simulator's, or a measured force proxy converted
    to N): with it, processing estimates each sleeper's force-normalised transfer
    function (:mod:`railldv.processing.transfer`).
    """

    recording_id: str
    ldv_velocity: Channel
    track: TrackGeometry
    camera_sleeper_times_s: np.ndarray | None
    camera_reference_times_s: np.ndarray | None
    ldv_reference_times_s: np.ndarray | None
    body_acceleration: Channel | None = None
    trackside: Trackside | None = None
    encoder: Encoder | None = None
    camera_source: str = "camera"
    sleeper_chainage_m: np.ndarray | None = None  # /camera/sleeper_chainage_m, one per sleeper
    metadata: dict[str, MetadataValue] = field(default_factory=dict)
    truth: dict[str, Any] = field(default_factory=dict)
    truth_attrs: dict[str, MetadataValue] = field(default_factory=dict)
    history: list[dict[str, Any]] = field(default_factory=list)
    source: str | None = None
    signal_level: Channel | None = None
    contact_force: Channel | None = None

    @property
    def has_camera(self) -> bool:
        """True when the recording carries camera (or encoder) sleeper times."""
        return self.camera_sleeper_times_s is not None

    @property
    def n_sleepers(self) -> int:
        """Number of sleepers the camera saw (0 without a camera)."""
        return 0 if self.camera_sleeper_times_s is None else len(self.camera_sleeper_times_s)

    def chainage_m(self, n_sleepers: int | None = None) -> np.ndarray:
        """Position of each sleeper along the line [m] (NaN when the recording gives none).

        ``/camera/sleeper_chainage_m`` (the track register's positions) when present, else
        ``chainage_start_m + direction * i * sleeper_spacing_m`` from the ``/track`` attrs.
        ``n_sleepers``: how many sleepers to place (default: the camera's); without a
        camera, the sleepers found in the LDV signal, the first at ``chainage_start_m``.
        """
        if self.sleeper_chainage_m is not None:
            return np.asarray(self.sleeper_chainage_m, float)
        n = self.n_sleepers if n_sleepers is None else n_sleepers
        track = self.track
        if track.chainage_start_m is None:
            return np.full(n, np.nan)
        return track.chainage_start_m + track.direction * np.arange(n) * track.sleeper_spacing_m

    def sampled_channels(self) -> dict[str, Channel]:
        """Every sampled channel by its HDF5 path."""
        channels = {"/ldv/velocity": self.ldv_velocity}
        if self.body_acceleration is not None:
            channels["/ldv/body_acceleration"] = self.body_acceleration
        if self.signal_level is not None:
            channels["/ldv/signal_level"] = self.signal_level
        if self.contact_force is not None:
            channels["/train/contact_force_n"] = self.contact_force
        if self.trackside is not None:
            channels["/trackside/acceleration"] = self.trackside.acceleration
        if self.encoder is not None:
            channels["/encoder/angle_rad"] = self.encoder.angle
        return channels


def _finite_positive(value: Any) -> bool:
    try:
        out = float(value)
    except (TypeError, ValueError):
        return False
    return math.isfinite(out) and out > 0


def _finite(value: Any) -> bool:
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def channel_problems(name: str, channel: Channel, units: str, ndim: int) -> list[str]:
    """What is wrong with a sampled channel (shape, dtype, units, sampling rate)."""
    problems = []
    shape = tuple(getattr(channel.data, "shape", ()))
    dtype = np.dtype(getattr(channel.data, "dtype", np.dtype(object)))
    if len(shape) != ndim:
        want = "(n,)" if ndim == 1 else "(n, k)"
        problems.append(f"{name}: shape {shape} must be {want}")
    elif shape[0] < 1 or (ndim == 2 and shape[1] < 1):
        problems.append(f"{name}: is empty (shape {shape})")
    elif shape[0] > MAX_SAMPLES:
        problems.append(f"{name}: declares {shape[0]} samples, more than {MAX_SAMPLES}")
    if dtype.kind != "f":
        problems.append(f"{name}: dtype {dtype} must be floating point (float32 or float64)")
    if channel.units != units:
        problems.append(f"{name}: units {channel.units!r} must be {units!r}")
    if not _finite_positive(channel.fs_hz):
        problems.append(f"{name}: sampling rate fs_hz must be finite and > 0, got "
                        f"{channel.fs_hz!r}")
    if not _finite(channel.t0_s):
        problems.append(f"{name}: t0_s must be finite, got {channel.t0_s!r}")
    return problems


def times_problems(name: str, times: Any, minimum: int) -> list[str]:
    """What is wrong with an event time list (dtype, NaN, order, count)."""
    arr = np.asarray(times)
    if arr.ndim != 1:
        return [f"{name}: shape {arr.shape} must be (n,)"]
    if arr.dtype.kind != "f":
        return [f"{name}: dtype {arr.dtype} must be floating point (times in seconds)"]
    problems = []
    if len(arr) < minimum:
        problems.append(f"{name}: has {len(arr)} entries, needs at least {minimum}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        problems.append(f"{name}: {bad.size} non-finite value(s) (NaN/inf), first at index "
                        f"{bad[0]}")
    elif len(arr) > 1:
        steps = np.diff(arr)
        back = np.flatnonzero(steps <= 0)
        if back.size:
            i = int(back[0])
            problems.append(f"{name}: times must increase strictly; index {i + 1} "
                            f"({float(arr[i + 1])!r}) is not after index {i} "
                            f"({float(arr[i])!r})")
    return problems


def recording_problems(rec: Recording) -> list[str]:
    """Every problem with ``rec`` as ``"field: message"`` strings (empty when valid)."""
    problems: list[str] = []
    if not isinstance(rec.recording_id, str) or not rec.recording_id.strip():
        problems.append("recording_id: must be a non-empty string")
    problems += channel_problems("/ldv/velocity", rec.ldv_velocity, VELOCITY_UNITS, 1)
    problems += _track_problems(rec.track)
    problems += _camera_problems(rec)
    if rec.body_acceleration is not None:
        problems += channel_problems("/ldv/body_acceleration", rec.body_acceleration,
                                     ACCELERATION_UNITS, 2)
    if rec.signal_level is not None:
        problems += _same_samples_problems(rec, "/ldv/signal_level", rec.signal_level,
                                           LEVEL_UNITS)
    if rec.contact_force is not None:
        problems += _same_samples_problems(rec, "/train/contact_force_n", rec.contact_force,
                                           FORCE_UNITS)
    if rec.trackside is not None:
        problems += _trackside_problems(rec.trackside)
    if rec.encoder is not None:
        problems += channel_problems("/encoder/angle_rad", rec.encoder.angle, ANGLE_UNITS, 1)
        geo = rec.encoder.geometry
        if not _finite_positive(geo.radius_m):
            problems.append(f"/encoder: radius_m must be finite and > 0, got {geo.radius_m!r}")
        for key in ("laser_offset_m", "first_sleeper_centre_m"):
            if not _finite(getattr(geo, key)):
                problems.append(f"/encoder: {key} must be finite")
    for key, value in {**rec.metadata, **rec.truth_attrs}.items():
        if not isinstance(value, str | int | float | bool | np.generic):
            problems.append(f"metadata {key!r}: value must be a string, number or boolean")
    problems += _chainage_problems(rec)
    if rec.camera_source not in ("camera", "encoder"):
        problems.append(f"/camera: source {rec.camera_source!r} must be 'camera' or 'encoder'")
    return problems


def _camera_problems(rec: Recording) -> list[str]:
    if rec.camera_sleeper_times_s is None:  # camera-free: LDV references optional
        if rec.camera_reference_times_s is not None:
            return ["/camera/reference_times_s: present without /camera/sleeper_times_s"]
        if rec.ldv_reference_times_s is None:
            return []
        return times_problems("/ldv/reference_times_s", rec.ldv_reference_times_s, 1)
    problems = times_problems("/camera/sleeper_times_s", rec.camera_sleeper_times_s, 2)
    if rec.camera_reference_times_s is None or rec.ldv_reference_times_s is None:
        missing = ("/camera/reference_times_s" if rec.camera_reference_times_s is None
                   else "/ldv/reference_times_s")
        return [*problems, f"{missing}: is missing; a camera needs reference objects seen "
                           "in both clocks"]
    problems += times_problems("/camera/reference_times_s", rec.camera_reference_times_s, 2)
    problems += times_problems("/ldv/reference_times_s", rec.ldv_reference_times_s, 2)
    n_cam, n_ldv = len(rec.camera_reference_times_s), len(rec.ldv_reference_times_s)
    if n_cam != n_ldv:
        problems.append(f"/camera/reference_times_s: {n_cam} reference objects but "
                        f"/ldv/reference_times_s has {n_ldv}; they must be the same objects")
    if not problems:
        problems += _references_inside(rec)
    return problems


def _same_samples_problems(rec: Recording, name: str, channel: Channel,
                           units: str) -> list[str]:
    """A 1-D channel that must be sampled with ``/ldv/velocity`` (fs_hz, t0_s, length)."""
    ldv = rec.ldv_velocity
    problems = channel_problems(name, channel, units, 1)
    if not problems and (channel.fs_hz != ldv.fs_hz or channel.t0_s != ldv.t0_s
                         or channel.n_samples != ldv.n_samples):
        problems.append(f"{name}: must share /ldv/velocity's samples (fs_hz, t0_s and "
                        "length)")
    return problems


def _track_problems(track: TrackGeometry) -> list[str]:
    problems = []
    for key in ("sleeper_spacing_m", "sleeper_width_m"):
        if not _finite_positive(getattr(track, key)):
            problems.append(f"/track: {key} must be finite and > 0, got "
                            f"{getattr(track, key)!r}")
    if not problems and track.sleeper_width_m >= track.sleeper_spacing_m:
        problems.append(f"/track: sleeper_width_m ({track.sleeper_width_m}) must be smaller "
                        f"than sleeper_spacing_m ({track.sleeper_spacing_m})")
    return problems


def _chainage_problems(rec: Recording) -> list[str]:
    problems = []
    track = rec.track
    if track.chainage_start_m is not None and not _finite(track.chainage_start_m):
        problems.append(f"/track: chainage_start_m must be finite, got "
                        f"{track.chainage_start_m!r}")
    if track.direction not in (1, -1):
        problems.append(f"/track: direction must be +1 or -1, got {track.direction!r}")
    if rec.sleeper_chainage_m is not None:
        name = "/camera/sleeper_chainage_m"
        ch = np.asarray(rec.sleeper_chainage_m)
        if ch.ndim != 1 or len(ch) != rec.n_sleepers:
            problems.append(f"{name}: shape {ch.shape} must be ({rec.n_sleepers},), one per "
                            "sleeper of /camera/sleeper_times_s")
        elif ch.dtype.kind != "f" or not np.all(np.isfinite(ch)):
            problems.append(f"{name}: must be finite floating-point positions [m]")
        elif len(ch) > 1 and not (np.all(np.diff(ch) > 0) or np.all(np.diff(ch) < 0)):
            problems.append(f"{name}: positions must increase or decrease strictly along "
                            "the run")
    return problems


def _references_inside(rec: Recording) -> list[str]:
    ldv = rec.ldv_velocity
    refs = np.asarray(rec.ldv_reference_times_s)
    if refs[0] < ldv.t0_s or refs[-1] > ldv.end_s:
        return [f"/ldv/reference_times_s: [{refs[0]:.6g}, {refs[-1]:.6g}] s must lie within "
                f"the LDV record [{ldv.t0_s:.6g}, {ldv.end_s:.6g}] s (LDV clock)"]
    return []


def _trackside_problems(trackside: Trackside) -> list[str]:
    problems = channel_problems("/trackside/acceleration", trackside.acceleration,
                                ACCELERATION_UNITS, 2)
    idx = np.asarray(trackside.sleeper_indices)
    shape = tuple(getattr(trackside.acceleration.data, "shape", ()))
    if idx.ndim != 1 or idx.dtype.kind not in "iu":
        problems.append("/trackside/sleeper_indices: must be a 1-D integer array")
    elif len(shape) == 2 and len(idx) != shape[1]:
        problems.append(f"/trackside/sleeper_indices: {len(idx)} entries for {shape[1]} "
                        "accelerometer columns")
    elif idx.size and idx.min() < 0:
        problems.append("/trackside/sleeper_indices: must be >= 0")
    return problems


# Laboratory (V-Track) geometry: the beam encoder replaces the camera (Section 2.2).

def spot_position_m(angle_rad: np.ndarray, geometry: EncoderGeometry) -> np.ndarray:
    """Laser-spot position along the track: radius * angle + Delta x [m]."""
    return geometry.radius_m * np.asarray(angle_rad, float) + geometry.laser_offset_m


def sleeper_times_from_encoder(angle: Channel, geometry: EncoderGeometry,
                               sleeper_spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Times at which the laser spot passes each sleeper centre (LDV clock).

    The angle must be unwrapped (cumulative over laps) and increasing; short
    plateaus from encoder quantisation are allowed. Crossing times are linearly
    interpolated between samples.

    Returns
    -------
    (times_s, sleeper_numbers)
        Crossing times [s] and the sleeper number ``k`` of each (counting along
        the run, so lap ``j`` of a ring of ``n`` sleepers repeats ``k mod n``).
    """
    position = spot_position_m(np.asarray(angle.data[:], float), geometry)
    if position.size < 2 or not np.all(np.isfinite(position)):
        raise RecordingError("/encoder/angle_rad: needs at least 2 finite samples")
    running = np.maximum.accumulate(position)
    if np.any(running - position > 0.5 * sleeper_spacing_m):
        raise RecordingError(
            "/encoder/angle_rad: the spot position runs backwards by more than half a "
            "sleeper spacing; give an unwrapped angle that increases with travel"
        )
    first = geometry.first_sleeper_centre_m
    k_lo = int(np.ceil((running[0] - first) / sleeper_spacing_m))
    k_hi = int(np.floor((running[-1] - first) / sleeper_spacing_m))
    numbers = np.arange(k_lo, k_hi + 1)
    centres = first + numbers * sleeper_spacing_m
    # First sample at or beyond each centre; interpolate from the one before it.
    after = np.clip(np.searchsorted(running, centres, side="left"), 1, len(running) - 1)
    x0, x1 = running[after - 1], running[after]
    frac = np.divide(centres - x0, x1 - x0, out=np.zeros_like(centres), where=x1 > x0)
    index = after - 1 + np.clip(frac, 0.0, 1.0)
    times = angle.t0_s + index / angle.fs_hz
    keep = np.concatenate([[True], np.diff(times) > 0])
    return times[keep], numbers[keep]
