"""Laboratory (V-Track) mode: encoder sleeper times, trackside velocity, Fig. 8 correlation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _pipeline_data import LAB, built

from railldv.io import write_recording
from railldv.processing.blocks import RecordingReader
from railldv.processing.pipeline import process_recording
from railldv.recording import Channel, Recording, TrackGeometry, Trackside
from railldv.results import QualityFlag


def test_trackside_integration_recovers_a_sine_velocity(tmp_path):
    fs_ldv, fs_side = 100e3, 25e3  # the accelerometers on their own, slower rate
    n = int(4.0 * fs_ldv)
    t_side = 0.01 + np.arange(int(4.0 * fs_side)) / fs_side
    f, amplitude = 310.0, 2e-3
    w = 2 * np.pi * f
    acc = amplitude * w * np.cos(w * t_side + 0.3)  # of velocity A sin(w t + 0.3)
    times = np.linspace(0.5, 3.5, 20)
    rec = Recording(
        recording_id="sine", ldv_velocity=Channel(np.zeros(n, np.float32), fs_ldv, "m/s"),
        track=TrackGeometry(0.1258, 0.04), camera_sleeper_times_s=times,
        camera_reference_times_s=times[[0, -1]], ldv_reference_times_s=times[[0, -1]],
        trackside=Trackside(Channel(np.column_stack([acc, -acc]), fs_side, "m/s^2", t0_s=0.01),
                            np.array([3, 4])))
    path = write_recording(tmp_path / "sine.h5", rec)
    lo, hi = int(1.2 * fs_ldv), int(1.25 * fs_ldv)
    expected = amplitude * np.sin(w * (np.arange(lo, hi) / fs_ldv) + 0.3)
    with RecordingReader(path, trackside_highpass_hz=12.5) as reader:
        first = reader.trackside_velocity(0, lo, hi)
        second = reader.trackside_velocity(1, lo, hi)
    # Linear interpolation from 25 kHz to the LDV times costs (pi f / fs)^2 / 2 = 0.8 %.
    assert np.max(np.abs(first - expected)) < 0.01 * amplitude
    np.testing.assert_allclose(second, -first, atol=1e-12)


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    path, rec = built(LAB, tmp_path_factory.mktemp("lab"))
    rec = dataclasses.replace(rec, source=str(path))
    return rec, process_recording(path, "vtrack-lab")


def test_lab_sleepers_from_the_encoder(lab):
    rec, result = lab
    assert result.summary.mode == "laboratory (encoder)"
    assert result.sync.offset_s == 0.0 and result.sync.drift == 0.0
    truth = np.asarray(rec.truth["ldv_sleeper_times_s"])
    # The encoder is sampled at 100 kHz; crossings are interpolated between samples.
    assert np.max(np.abs(result.sleepers["time_s"] - truth)) < 1e-5
    speed_error = result.sleepers["speed_kmh"] / np.asarray(rec.truth["speed_kmh"]) - 1
    assert np.max(np.abs(speed_error)) < 0.02
    # The references of an encoder recording are its first and last sleepers, not joints.
    assert not (result.sleepers["flags"] & int(QualityFlag.NEAR_REFERENCE)).any()


def test_ldv_vibration_correlates_with_trackside_velocity(lab):
    _, result = lab
    side = result.trackside
    assert list(side["sleeper"]) == list(LAB.trackside_sleepers)
    assert list(side["trackside_column"]) == [0, 1, 2]
    # Centre segment, on the sleeper (Fig. 8): measured 0.92-0.97 with seed 0.
    assert (side["correlation"] > 0.85).all()
    # RMS ratio measured 1.13, 1.23, 1.02 (the whole d / v window, the default; with
    # process.window_margin_factor = 1, 0.05 mm a side here, the second sleeper reads 1.39:
    # the separation on these 40 mm segments is that sensitive to its window's edges).
    ratio = side["rms_vibration_centre"] / side["rms_trackside_velocity"]
    assert ((ratio > 0.75) & (ratio < 1.3)).all()
    # The encoder places the spot to a fraction of a millimetre: the adaptive weighting
    # (default) keeps the centre segment alone, so its weighted correlation is the centre's.
    assert (result.sleepers["weight_width_m"] < 1e-3).all()
    assert (result.sleepers["n_segments"] == 1).all()
    np.testing.assert_array_equal(side["correlation_weighted"], side["correlation"])
    assert result.summary.trackside.highpass_hz == pytest.approx(50.0 / 4)


def test_paper_weighting_dilutes_the_trackside_correlation(lab):
    # Averaged over all nine offset segments the outer ones look at the ballast: lower.
    rec, _ = lab
    side = process_recording(rec.source, "vtrack-lab", weighting="paper").trackside
    assert (side["correlation_weighted"] < side["correlation"]).all()
