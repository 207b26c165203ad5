"""V-Track laboratory mode: sleeper-centre times from the beam angle (Section 2.2)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from railldv.errors import RecordingError
from railldv.io import convert_recording, read_recording
from railldv.processing import sleeper_speeds_kmh, sleeper_times_from_encoder, synchronise
from railldv.processing.lab import lab_centre_times
from railldv.recording import Channel, EncoderGeometry

FS_HZ = 10_000.0
GEOMETRY = EncoderGeometry(radius_m=1.5, laser_offset_m=0.063, first_sleeper_centre_m=0.05)
SPACING_M = 0.1258  # d_s of V-Track (Table A1)
OMEGA0, ALPHA = 0.3, 0.05  # rad/s, rad/s^2: 1.6 -> 3.7 km/h over 10 s


def _angle(duration_s=10.0):
    t = np.arange(int(duration_s * FS_HZ)) / FS_HZ
    return t, OMEGA0 * t + 0.5 * ALPHA * t**2


def test_crossing_times_match_the_closed_form():
    _, angle = _angle()
    times, numbers = sleeper_times_from_encoder(Channel(angle, FS_HZ, "rad"), GEOMETRY,
                                                SPACING_M)
    # Spot at R theta(t) + dx = c_k  =>  alpha t^2 / 2 + omega0 t - (c_k - dx) / R = 0
    centres = GEOMETRY.first_sleeper_centre_m + numbers * SPACING_M
    rhs = (centres - GEOMETRY.laser_offset_m) / GEOMETRY.radius_m
    exact = (-OMEGA0 + np.sqrt(OMEGA0**2 + 2 * ALPHA * rhs)) / ALPHA
    # The spot starts 13 mm past sleeper 0, so the first centre it crosses is sleeper 1.
    assert numbers[0] == 1
    assert numbers[-1] == int((GEOMETRY.radius_m * angle[-1] + 0.063 - 0.05) // SPACING_M)
    np.testing.assert_array_equal(np.diff(numbers), 1)
    np.testing.assert_allclose(times, exact, atol=1e-7)
    # Speed from these times is the rig's speed R (omega0 + alpha t).
    truth_kmh = GEOMETRY.radius_m * (OMEGA0 + ALPHA * exact) * 3.6
    np.testing.assert_allclose(sleeper_speeds_kmh(times, SPACING_M), truth_kmh, rtol=1e-4)


def test_quantised_encoder_and_backwards_motion():
    t, angle = _angle()
    step = 2 * np.pi / 4096  # 12-bit encoder: plateaus between counts
    quantised = np.floor(angle / step) * step
    times, _ = sleeper_times_from_encoder(Channel(quantised, FS_HZ, "rad"), GEOMETRY,
                                          SPACING_M)
    exact, _ = sleeper_times_from_encoder(Channel(angle, FS_HZ, "rad"), GEOMETRY, SPACING_M)
    # One count is 2.3 mm of track: a few ms at these speeds.
    assert np.max(np.abs(times - exact)) < 10e-3
    back = angle.copy()
    back[50_000:] = back[50_000] - 0.1 * (t[50_000:] - t[50_000])  # beam turns back
    with pytest.raises(RecordingError, match="runs backwards"):
        sleeper_times_from_encoder(Channel(back, FS_HZ, "rad"), GEOMETRY, SPACING_M)


def test_import_lab_recording_from_encoder(tmp_path):
    t, angle = _angle(4.0)
    src = tmp_path / "vtrack.csv"
    pd.DataFrame({"t": t, "ldv": np.zeros_like(t), "angle_deg": np.rad2deg(angle)}).to_csv(
        src, index=False)
    mapping = tmp_path / "lab.toml"
    mapping.write_text("""recording_id = "vtrack-lap"
[ldv]
velocity = "ldv"
fs_from = "t"
[camera]
from_encoder = true
[track]
sleeper_spacing_m = 0.1258
sleeper_width_m = 0.04
[encoder]
angle = "angle_deg"
fs_from = "t"
units = "deg"
radius_m = 1.5
laser_offset_m = 0.063
first_sleeper_centre_m = 0.05
""")
    rec = convert_recording(src, mapping, tmp_path / "lab.h5")
    again = read_recording(tmp_path / "lab.h5")
    assert again.camera_source == "encoder"
    expected, _ = sleeper_times_from_encoder(Channel(angle, FS_HZ, "rad"), GEOMETRY, SPACING_M)
    np.testing.assert_allclose(rec.camera_sleeper_times_s, expected, atol=1e-9)
    sync = synchronise(rec.camera_reference_times_s, rec.ldv_reference_times_s)
    assert sync.offset_s == 0.0 and sync.drift == 0.0
    np.testing.assert_allclose(lab_centre_times(again), expected, atol=1e-9)
    # stored times that the encoder does not confirm (one moved by 2 samples, one missing)
    moved = again.camera_sleeper_times_s.copy()
    moved[3] += 2 / FS_HZ
    for stored in (moved, again.camera_sleeper_times_s[:-1]):
        with pytest.raises(RecordingError, match="disagree with the"):
            lab_centre_times(dataclasses.replace(again, camera_sleeper_times_s=stored))
