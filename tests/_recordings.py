"""Synthetic recordings with known clock offset, drift and speed profile."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.recording import Channel, Encoder, EncoderGeometry, Recording, TrackGeometry, Trackside
from railldv.rng import generator

SPACING_M = 0.6
WIDTH_M = 0.22


def passage_times(speed_of_t, spacing_m: float, duration_s: float, t_start_s: float = 0.5,
                  step_s: float = 1e-4) -> np.ndarray:
    """Times at which a spot moving at speed_of_t(t) passes x = i * spacing (i = 0, 1, ...)."""
    t = np.arange(t_start_s, duration_s, step_s)
    v = speed_of_t(t)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * step_s)])
    marks = np.arange(0.0, x[-1], spacing_m)
    return np.interp(marks, x, t)


def synthetic_recording(*, fs_hz: float = 5000.0, duration_s: float = 8.0,
                        offset_s: float = 0.3, drift: float = 0.0, seed: int = 1,
                        extras: bool = True) -> Recording:
    """LDV clock = offset + (1 + drift) * camera clock; train accelerating 15 -> 25 km/h."""
    rng = generator(seed, "synthetic-recording")
    n = int(duration_s * fs_hz)
    speed = lambda t: (15 + 10 * t / duration_s) / 3.6  # noqa: E731
    ldv_sleepers = passage_times(speed, SPACING_M, duration_s - 0.5)
    cam_sleepers = (ldv_sleepers - offset_s) / (1 + drift)
    m = len(ldv_sleepers)
    refs = ldv_sleepers[[1, m // 3, 2 * m // 3, m - 2]]
    velocity = 1e-3 * rng.standard_normal(n).astype(np.float32)
    rec = Recording(
        recording_id="synthetic-A",
        ldv_velocity=Channel(velocity, fs_hz, "m/s"),
        track=TrackGeometry(SPACING_M, WIDTH_M),
        camera_sleeper_times_s=cam_sleepers,
        camera_reference_times_s=(refs - offset_s) / (1 + drift),
        ldv_reference_times_s=refs,
        metadata={"line": "Rotterdam test", "speed_band_kmh": 20.0, "calibrated": True},
        truth={"ldv_sleeper_times_s": ldv_sleepers},
        truth_attrs={"clock_offset_s": offset_s, "clock_drift": drift},
    )
    if extras:
        rec.body_acceleration = Channel(rng.standard_normal((n, 2)), fs_hz, "m/s^2")
        rec.trackside = Trackside(Channel(rng.standard_normal((n // 2, 3)), fs_hz / 2, "m/s^2",
                                          t0_s=0.25), np.array([4, 5, 6]))
        rec.encoder = Encoder(Channel(np.linspace(0, 30, n), fs_hz, "rad"),
                              EncoderGeometry(radius_m=0.5, laser_offset_m=0.063,
                                              first_sleeper_centre_m=0.01))
    return rec


@pytest.fixture
def recording() -> Recording:
    return synthetic_recording()


@pytest.fixture
def make_recording():
    return synthetic_recording


@pytest.fixture
def passages():
    return passage_times
