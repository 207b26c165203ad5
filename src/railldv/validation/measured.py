"""What validation takes from a recording: trackside passes and LDV noise segments.

**Trackside passes.** A trackside accelerometer on sleeper s (``/trackside/sleeper_indices``,
an index into the camera's sleeper list) is passed by the wheel once per lap. With an
encoder (laboratory mode) the contact position is ``radius * angle`` and the ring's
circumference ``2 pi radius``; a pass is every stretch where the contact point is within
``half_width`` of the sleeper centre plus a whole number of laps. Without an encoder
(field), the one pass at the sleeper's own centre time is used: the wheel is over the
sleeper ``Delta x / v`` after the spot (``ldv.laser_wheel_offset_m`` of the config). The
velocity of each pass is the acceleration integrated in the frequency domain
(:func:`railldv.processing.integrate.integrate_acceleration`, Brandt & Brincker 2014)
over the pass plus ``3 / f_c`` of margin on each side, which is then dropped.

**Noise segments.** The LDV centre segment of every sleeper (``d / v`` at the sleeper
centre, as ``process --weighting centre``), from the pipeline's sleeper centres and
speeds (:func:`railldv.processing.pipeline.prepare_recording`).

**Speeds.** Passes and sleepers are grouped by ``round(v / speed_bin_kmh)``; each
group is one speed, simulated at the mean speed of its members.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railldv.config import RailLdvConfig
from railldv.processing.integrate import default_margin_samples, integrate_acceleration
from railldv.processing.lab import sleeper_times_from_encoder
from railldv.processing.options import resolve_options
from railldv.processing.pipeline import prepare_recording
from railldv.processing.segmentation import plan_centre_segments
from railldv.recording import Recording
from railldv.units import KMH_PER_MS
from railldv.validation.options import ValidationOptions

NO_TRACKSIDE_MESSAGE = (
    "the recording has no trackside accelerometers (/trackside): the simulated sleeper "
    "vibration cannot be checked against an independent measurement, and calibration of "
    "track parameters is not possible from it; the speckle-noise comparison still runs (it "
    "needs only the LDV channel and the sleeper times). Add /trackside/acceleration and "
    "/trackside/sleeper_indices (see docs/recording-format.md) to validate the track model.")


@dataclass(frozen=True, eq=False)
class TracksidePass:
    """One wheel pass over an instrumented sleeper: the integrated velocity [m/s]."""

    column: int
    sleeper: int  # index into the camera's sleeper list
    speed_kmh: float
    start_s: float
    velocity: np.ndarray


@dataclass(frozen=True)
class NoiseSegment:
    """The LDV centre segment of one sleeper (sample range of /ldv/velocity)."""

    sleeper: int
    speed_kmh: float
    start: int
    stop: int


@dataclass(eq=False)
class MeasuredData:
    """Everything validation reads from one recording."""

    path: Path
    recording_id: str
    ldv_fs_hz: float
    lab_mode: bool
    passes: list[TracksidePass] = field(default_factory=list)
    noise_segments: list[NoiseSegment] = field(default_factory=list)
    trackside_fs_hz: float | None = None
    message: str | None = None

    @property
    def has_trackside(self) -> bool:
        return self.trackside_fs_hz is not None


def speed_key(speed_kmh: float, bin_kmh: float) -> int:
    """The speed group of a pass or sleeper."""
    return round(speed_kmh / bin_kmh)


def _integrate_pass(rec: Recording, column: int, t_a: float, t_b: float,
                    highpass_hz: float) -> tuple[float, np.ndarray] | None:
    ch = rec.trackside.acceleration
    fs = ch.fs_hz
    a = math.ceil((t_a - ch.t0_s) * fs)
    b = math.floor((t_b - ch.t0_s) * fs) + 1
    if a < 0 or b > ch.n_samples or b - a < 16:
        return None
    margin = default_margin_samples(fs, highpass_hz)
    lo, hi = max(0, a - margin), min(ch.n_samples, b + margin)
    acc = np.asarray(ch.read(lo, hi), float)[:, column]
    vel = integrate_acceleration(acc, fs, highpass_hz)
    return ch.t0_s + a / fs, vel[a - lo: b - lo]


def _lab_windows(rec: Recording, sleeper: int, half_width_m: float
                 ) -> list[tuple[float, float]]:
    """(t_start, t_end) of every pass of the contact point over camera sleeper ``sleeper``."""
    enc = rec.encoder
    geo = enc.geometry
    _, numbers = sleeper_times_from_encoder(enc.angle, geo, rec.track.sleeper_spacing_m)
    centre = geo.first_sleeper_centre_m + numbers[sleeper] * rec.track.sleeper_spacing_m
    position = np.maximum.accumulate(geo.radius_m * np.asarray(enc.angle.data[:], float))
    times = enc.angle.times_s()
    lap = 2 * math.pi * geo.radius_m
    m_lo = math.ceil((position[0] + half_width_m - centre) / lap)
    m_hi = math.floor((position[-1] - half_width_m - centre) / lap)
    out = []
    for m in range(m_lo, m_hi + 1):
        target = centre + m * lap
        t_a, t_b = np.interp([target - half_width_m, target + half_width_m], position, times)
        out.append((float(t_a), float(t_b)))
    return out


def trackside_passes(rec: Recording, centres_s: np.ndarray, speeds_m_s: np.ndarray,
                     config: RailLdvConfig, options: ValidationOptions) -> list[TracksidePass]:
    """Every pass over every instrumented sleeper, with its integrated velocity."""
    half_width = options.half_width_spacings * rec.track.sleeper_spacing_m
    highpass = options.resolved_highpass_hz(config)
    passes = []
    lab = rec.encoder is not None and rec.camera_source == "encoder"
    for column, sleeper in enumerate(np.asarray(rec.trackside.sleeper_indices)):
        sleeper = int(sleeper)
        if not 0 <= sleeper < centres_s.size:
            continue
        if lab:
            windows = _lab_windows(rec, sleeper, half_width)
        else:
            v = float(speeds_m_s[sleeper])
            t_wheel = centres_s[sleeper] + config.ldv.laser_wheel_offset_m / v
            windows = [(t_wheel - half_width / v, t_wheel + half_width / v)]
        for t_a, t_b in windows:
            got = _integrate_pass(rec, column, t_a, t_b, highpass)
            if got is not None:
                speed = 2 * half_width / (t_b - t_a) * KMH_PER_MS
                passes.append(TracksidePass(column, sleeper, speed, got[0], got[1]))
    return passes


def noise_segments(prep, config: RailLdvConfig) -> list[NoiseSegment]:
    """The centre segment of every sleeper with a valid one."""
    from railldv.processing.segmentation import DEFAULT_MIN_SAMPLES
    from railldv.separation.method import minimum_length

    rec = prep.recording
    ldv = rec.ldv_velocity
    plan = plan_centre_segments(
        prep.centre_times_s, prep.speeds_m_s, fs_hz=ldv.fs_hz, n_samples=ldv.n_samples,
        t0_s=ldv.t0_s, sleeper_width_m=rec.track.sleeper_width_m,
        sleeper_spacing_m=rec.track.sleeper_spacing_m,
        min_samples=max(DEFAULT_MIN_SAMPLES, minimum_length(config.separation)))
    out = []
    for i in range(plan.n_sleepers):
        if plan.valid[i, 0]:
            out.append(NoiseSegment(i, float(prep.speeds_m_s[i] * KMH_PER_MS),
                                    int(plan.start[i, 0]), int(plan.stop[i, 0])))
    return out


def read_measured(path: str | os.PathLike, config: RailLdvConfig,
                  options: ValidationOptions) -> MeasuredData:
    """Validate the recording and collect its trackside passes and noise segments."""
    prep = prepare_recording(path, config, resolve_options({"weighting": "centre"}))
    rec = prep.recording
    data = MeasuredData(Path(path), rec.recording_id, rec.ldv_velocity.fs_hz, prep.lab_mode)
    data.noise_segments = noise_segments(prep, config)
    if rec.trackside is None:
        data.message = NO_TRACKSIDE_MESSAGE
        return data
    data.trackside_fs_hz = rec.trackside.acceleration.fs_hz
    data.passes = trackside_passes(rec, prep.centre_times_s, prep.speeds_m_s, config, options)
    if not data.passes:
        data.message = ("the trackside accelerometers have no complete wheel pass inside the "
                        "record (the wheel must be within the window on both sides of the "
                        "sleeper); only the noise comparison runs")
    return data
