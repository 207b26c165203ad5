"""``railldv process`` without a camera, and the camera-free check beside a camera."""

from __future__ import annotations

import subprocess
import sys

import h5py
import numpy as np
import pytest

from railldv.config import load_config
from railldv.errors import RecordingError
from railldv.io import read_recording, write_recording
from railldv.processing.pipeline import process_recording
from railldv.recording import Channel
from railldv.speckle.surface import SurfaceScattering
from railldv.synthetic.parts import without_camera
from railldv.synthetic.simple import SimpleFieldSpec, simple_field_recording

N = 30


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("camera-free")
    spec = SimpleFieldSpec(n_sleepers=N, speed_min_kmh=8.0, speed_max_kmh=24.0, seed=51,
                           noise_bins=3, noise_bank_pitches=3, scattering=SurfaceScattering(),
                           recording_id="with-camera")
    rec = simple_field_recording(spec)
    camera = write_recording(folder / "camera.h5", rec)
    rec.recording_id = "no-camera"
    free = write_recording(folder / "free.h5", without_camera(rec))
    return camera, free


def test_recording_without_camera_round_trips(files):
    _, free = files
    with h5py.File(free, "r") as f:
        assert "camera" not in f and "reference_times_s" not in f["ldv"]
        assert f["ldv/signal_level"].attrs["units"] == "1"
    rec = read_recording(free, lazy=False)
    assert not rec.has_camera and rec.n_sleepers == 0
    assert rec.signal_level.n_samples == rec.ldv_velocity.n_samples


def test_signal_level_must_share_the_velocity_samples(files, tmp_path):
    rec = read_recording(files[1], lazy=False)
    rec.signal_level = Channel(np.asarray(rec.signal_level.data)[:-5], 100e3, "1")
    with pytest.raises(RecordingError, match="signal_level: must share"):
        write_recording(tmp_path / "bad.h5", rec)


def test_camera_free_processing_matches_the_truth(files):
    camera, free = files
    result = process_recording(free)
    truth = read_recording(camera, lazy=False).truth
    s = result.summary
    assert s.mode == "field (camera-free)" and s.sync is None and result.sync is None
    assert s.passages.source == "ldv" and s.passages.used_signal_level
    frame = result.sleepers
    t_true = np.asarray(truth["ldv_sleeper_times_s"])
    nearest = np.abs(frame["time_s"].to_numpy()[:, None] - t_true[None, :]).argmin(axis=0)
    err = frame["time_s"].to_numpy()[nearest] - t_true
    assert np.median(np.abs(err)) < 5e-3
    speed = frame["speed_kmh"].to_numpy()[nearest] / np.asarray(truth["speed_kmh"])
    assert np.median(np.abs(speed - 1)) < 0.03
    assert np.all(frame["passage_confidence"].between(0, 1))
    # SNR of the camera-free run agrees with the truth on the same sleepers: the default
    # adaptive weighting measures the sleeper surface
    assert abs(np.median(frame["snr_db"].to_numpy()[nearest] - truth["snr_db_surface"])) < 3


def test_camera_run_reports_agreement_with_camera_free(files):
    camera, _ = files
    result = process_recording(camera)
    p = result.summary.passages
    assert result.summary.mode == "field (camera)" and p.source == "camera" and p.detected
    assert p.camera_sleepers == N and p.camera_found_fraction >= 0.97
    assert p.median_abs_time_difference_s < 5e-3 and p.median_abs_speed_difference < 0.03
    assert "camera-free check found" in p.line()
    assert result.sleepers["passage_confidence"].notna().mean() >= 0.97
    free = process_recording(camera, options={"sleeper_source": "ldv"})
    # Same sleepers found either way: the camera-free run's SNR of each camera sleeper agrees.
    t_free = free.sleepers["time_s"].to_numpy()
    t_cam = result.sleepers["time_s"].to_numpy()
    match = np.abs(t_free[:, None] - t_cam[None, :]).argmin(axis=0)
    diff = free.sleepers["snr_db"].to_numpy()[match] - result.sleepers["snr_db"].to_numpy()
    assert np.median(np.abs(diff)) < 1.0
    off = process_recording(camera, options={"passage_check": False})
    assert not off.summary.passages.detected and off.sleepers["passage_confidence"].isna().all()


def test_camera_source_without_camera_is_an_error(files):
    with pytest.raises(RecordingError, match="no /camera group"):
        process_recording(files[1], options={"sleeper_source": "camera"})


def test_no_sleeper_pattern_fails_with_one_line(files, tmp_path):
    from railldv.speckle import simulate_speckle

    rec = read_recording(files[1], lazy=False)
    noise = simulate_speckle(load_config("ballasted"), 15.0, 3.0, fs_hz=100e3, seed=2,
                             task="no-pattern")
    rec.ldv_velocity = Channel(noise.astype(np.float32), 100e3, "m/s")
    rec.signal_level = None
    rec.body_acceleration = None
    path = write_recording(tmp_path / "noise.h5", rec)
    with pytest.raises(RecordingError, match="camera-free mode: no sleeper pattern"):
        process_recording(path)
    proc = subprocess.run([sys.executable, "-m", "railldv", "process", str(path), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert "no sleeper pattern" in proc.stderr and "Traceback" not in proc.stderr


def test_import_mapping_without_camera_processes_camera_free(files, tmp_path):
    from railldv.io import convert_recording, load_mapping

    free = read_recording(files[1], lazy=False)
    volts = np.asarray(free.ldv_velocity.data, float) / 5e-3  # 5 mm/s per V
    level_percent = 100.0 * np.asarray(free.signal_level.data, float)
    with h5py.File(tmp_path / "daq.h5", "w") as f:
        f["LDV/volts"] = volts
        f["LDV/level"] = level_percent
    mapping = tmp_path / "map.toml"
    mapping.write_text(
        '[ldv]\nvelocity = "LDV/volts"\nfs_hz = 100000\nunits = "mm/s"\nscale = 5.0\n'
        'signal_level = "LDV/level"\nsignal_level_scale = 0.01\n'
        '[track]\nsleeper_spacing_m = 0.6\nsleeper_width_m = 0.22\n')
    assert load_mapping(mapping).camera is None
    rec = convert_recording(tmp_path / "daq.h5", mapping, tmp_path / "imported.h5")
    assert not rec.has_camera and rec.ldv_reference_times_s is None
    np.testing.assert_allclose(np.asarray(rec.ldv_velocity.data[:]),
                               np.asarray(free.ldv_velocity.data), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(rec.signal_level.data[:]),
                               np.asarray(free.signal_level.data), rtol=1e-6)
    imported = process_recording(tmp_path / "imported.h5")
    direct = process_recording(files[1])
    assert imported.summary.passages.source == "ldv"
    assert imported.summary.passages.used_signal_level
    np.testing.assert_allclose(imported.sleepers["time_s"], direct.sleepers["time_s"],
                               atol=1e-6)


def test_import_mapping_with_camera_still_needs_ldv_references(tmp_path):
    from railldv.errors import ConfigError
    from railldv.io import load_mapping

    mapping = tmp_path / "map.toml"
    mapping.write_text(
        '[ldv]\nvelocity = "v"\nfs_hz = 1000\n'
        '[camera]\nsleeper_times = "cam"\nreference_times = "refs"\n'
        '[track]\nsleeper_spacing_m = 0.6\nsleeper_width_m = 0.22\n')
    with pytest.raises(ConfigError, match="leave \\[camera\\] out for camera-free"):
        load_mapping(mapping)


def _with_trackside(path, out, columns=(5, 20)):
    from railldv.recording import Trackside

    rec = read_recording(path, lazy=False)
    v = np.asarray(rec.ldv_velocity.data, float)
    acc = np.gradient(v, 1 / rec.ldv_velocity.fs_hz)
    rec.trackside = Trackside(Channel(np.column_stack([acc] * len(columns)), 100e3, "m/s^2"),
                              np.asarray(columns, np.int64))
    return write_recording(out, rec)


def test_trackside_follows_the_camera_sleeper_when_sleepers_come_from_the_ldv(files, tmp_path):
    path = _with_trackside(files[0], tmp_path / "side.h5")
    camera = process_recording(path, options={"passage_check": False})
    free = process_recording(path, options={"sleeper_source": "ldv"})
    assert free.summary.passages.source == "ldv" and free.summary.trackside.note is None
    # The LDV finds sleepers past the camera's first one: the rows differ, the times agree.
    t_cam = camera.sleepers["time_s"].to_numpy()[camera.trackside["sleeper"].to_numpy()]
    t_free = free.sleepers["time_s"].to_numpy()[free.trackside["sleeper"].to_numpy()]
    assert list(free.trackside["trackside_column"]) == [0, 1]
    assert np.all(np.abs(t_free - t_cam) < 5e-3)
    assert free.trackside["correlation"].notna().all()


def test_trackside_without_camera_says_why_it_is_not_compared(files, tmp_path):
    path = _with_trackside(files[1], tmp_path / "side-free.h5")
    result = process_recording(path)
    assert result.trackside is None and result.summary.trackside.sleepers == ()
    note = result.summary.trackside.note
    assert note.startswith("2 trackside accelerometer(s) not compared") and "no camera" in note
    from railldv.report.recording import _clocks

    assert note in _clocks(result)
