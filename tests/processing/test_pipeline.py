"""End to end on a synthetic field recording with known truth (railldv.processing.pipeline)."""

from __future__ import annotations

import numpy as np
import pytest
from _pipeline_data import FIELD, built
from scipy.stats import spearmanr

from railldv.processing.pipeline import process_recording
from railldv.results import QualityFlag


@pytest.fixture(scope="module")
def field(tmp_path_factory):
    path, rec = built(FIELD, tmp_path_factory.mktemp("field"))
    return path, rec, process_recording(path, "ballasted", weighting="paper")


@pytest.fixture(scope="module")
def field_centre(field):
    return process_recording(field[0], "ballasted", weighting="centre")


def test_every_sleeper_found_at_its_time(field):
    _, rec, result = field
    truth = np.asarray(rec.truth["ldv_sleeper_times_s"])
    frame = result.sleepers
    assert list(frame["sleeper"]) == list(range(len(truth)))
    # Camera detection jitter is 0.2 ms; the clock fit adds less than that.
    assert np.max(np.abs(frame["time_s"] - truth)) < 1e-3
    assert (frame["n_segments"] == 9).all()
    assert not (frame["flags"] & int(QualityFlag.NO_RESULT | QualityFlag.SEPARATION_FAILED)).any()


def test_speed_within_two_percent(field):
    _, rec, result = field
    error = result.sleepers["speed_kmh"] / np.asarray(rec.truth["speed_kmh"]) - 1
    assert np.max(np.abs(error)) < 0.02


def test_clock_offset_and_drift_recovered(field):
    _, rec, result = field
    offset, drift = rec.truth_attrs["clock_offset_s"], rec.truth_attrs["clock_drift"]
    cam = np.asarray(rec.camera_sleeper_times_s)
    true_map = offset + (1 + drift) * cam
    # Over the whole record the fitted map is within 1 ms of the true one.
    assert np.max(np.abs(result.sync.camera_to_ldv(cam) - true_map)) < 1e-3
    assert result.sync.method == "offset+drift"
    assert result.summary.sync.exceeds_tolerance is False


def test_estimated_snr_ranks_like_the_true_snr(field, field_centre):
    _, rec, result = field
    truth = rec.truth
    # Gaussian weighting estimates the SNR over the nine offset segments (Section 5.3),
    # whose outer ones reach onto the ballast: its truth is the same weighting of the
    # true components at the true centres (measured rho 0.95 with seed 0).
    rho = spearmanr(result.sleepers["snr_db"], np.asarray(truth["snr_db_weighted"])).statistic
    assert rho > 0.85
    # The centre-only cut (Section 4) estimates the centre segment (measured rho 0.92).
    rho_centre = spearmanr(field_centre.sleepers["snr_db"],
                           np.asarray(truth["snr_db"])).statistic
    assert rho_centre > 0.85
    # Noise is measured well either way; vibration is diluted by the ballast segments.
    noise_ratio = result.sleepers["rms_noise_m_s"] / np.asarray(truth["rms_noise_weighted"])
    assert 0.85 < np.median(noise_ratio) < 1.15
    vib_ratio = field_centre.sleepers["rms_vibration_m_s"] / np.asarray(truth["rms_vibration"])
    assert 0.8 < np.median(vib_ratio) < 1.1


def test_dominant_frequency_of_each_sleeper(field):
    _, rec, result = field
    error = result.sleepers["dominant_frequency_hz"] - np.asarray(
        rec.truth["dominant_frequency_hz"])
    assert np.median(np.abs(error)) < 10.0  # resonances of 110-250 Hz, segments of 26-160 ms


def test_metadata_names_the_body_correction(field):
    _, _, result = field
    body = result.summary.body_correction
    assert body.used is True and body.channel_present is True
    assert body.highpass_hz == pytest.approx(80.0 / 4)
    assert body.sleepers_not_fully_covered == 0


@pytest.fixture(scope="module")
def field_adaptive(field):
    return process_recording(field[0], "ballasted")  # the default: adaptive weighting


def test_position_uncertainty_is_calibrated(field_adaptive, field):
    _, rec, _ = field
    frame = field_adaptive.sleepers
    error_m = (frame["time_s"] - np.asarray(rec.truth["ldv_sleeper_times_s"])) * (
        frame["speed_kmh"] / 3.6)
    z = error_m / frame["position_uncertainty_m"]
    # The stated uncertainty is the spread of the actual centre errors (60 sleepers:
    # the RMS z-score of a calibrated sigma lies within about +-20 % of 1).
    assert 0.7 < np.sqrt(np.mean(z ** 2)) < 1.4
    assert field_adaptive.summary.camera_jitter_s == pytest.approx(
        rec.truth_attrs["camera_jitter_s"], rel=0.35)


def test_adaptive_weighting_measures_the_sleeper_surface(field_adaptive, field):
    _, rec, paper = field
    truth = np.asarray(rec.truth["snr_db_surface"])
    frame = field_adaptive.sleepers
    # 0.2 ms of jitter is 0.3-1.7 mm of track: the weights collapse onto the centre ...
    assert (frame["weight_width_m"] < 0.01).all() and (frame["n_segments"] == 1).all()
    assert field_adaptive.summary.weighting == "adaptive"
    # ... and each segment is the crossing shortened by f sigma at both ends, (d - 2 f sigma)
    # / v, with f = process.window_margin_factor (0 by default: the whole d / v)
    speed = frame["speed_kmh"] / 3.6
    margin_factor = field_adaptive.options.window_margin_factor
    np.testing.assert_allclose(
        frame["segment_duration_s"] * speed,
        rec.track.sleeper_width_m - 2 * margin_factor * frame["position_uncertainty_m"])
    # ... so the SNR is the sleeper's, not an average with the ballast (paper's weights).
    adaptive_error = np.median(np.abs(frame["snr_db"] - truth))
    paper_error = np.median(np.abs(paper.sleepers["snr_db"] - truth))
    assert adaptive_error < paper_error - 2.0
    assert spearmanr(frame["snr_db"], truth).statistic > 0.9
