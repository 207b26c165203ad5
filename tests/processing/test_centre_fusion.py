"""Camera centres fused with the sleeper passages the LDV signal shows (adaptive weighting)."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.io import read_recording, write_recording
from railldv.processing.centres import sleeper_centres
from railldv.processing.options import ProcessOptions
from railldv.processing.pipeline import process_recording
from railldv.processing.uncertainty import camera_time_sigma_s
from railldv.speckle.surface import SurfaceScattering
from railldv.synthetic.simple import SimpleFieldSpec, simple_field_recording

N = 40
JITTER_S = 4e-3


@pytest.fixture(scope="module")
def jittery(tmp_path_factory):
    spec = SimpleFieldSpec(n_sleepers=N, speed_min_kmh=8.0, speed_max_kmh=30.0, seed=61,
                           noise_bins=3, noise_bank_pitches=3, scattering=SurfaceScattering(),
                           camera_jitter_s=JITTER_S, reference_jitter_s=1e-3,
                           recording_id="jittery-camera")
    path = write_recording(tmp_path_factory.mktemp("fusion") / "jittery.h5",
                           simple_field_recording(spec))
    return path, read_recording(path, lazy=False)


def test_fused_centres_are_nearer_the_truth_and_know_it(jittery):
    path, rec = jittery
    truth = np.asarray(rec.truth["ldv_sleeper_times_s"])
    fused = sleeper_centres(rec, path, ProcessOptions())
    camera = sleeper_centres(rec, path, ProcessOptions(fuse_passages=False))
    assert fused.source == camera.source == "camera"
    err_fused = fused.centre_times_s - truth
    err_camera = camera.centre_times_s - truth
    # the camera alone is off by its jitter; the detector's centres are several times better
    assert np.median(np.abs(err_fused)) < 0.5 * np.median(np.abs(err_camera))
    _, camera_sigma = camera_time_sigma_s(rec, camera.sync)
    assert np.all(fused.time_sigma_s <= camera_sigma)
    was_fused = fused.time_sigma_s < camera_sigma
    assert was_fused.sum() == fused.n_fused >= 0.6 * N
    # the reported uncertainty is the size of the actual error (not a unit or sign slip);
    # robust sd: next to the slip below a few detector errors pass the gate
    robust_sd = 1.4826 * np.median(np.abs(err_fused[was_fused]))
    ratio = robust_sd / np.median(fused.time_sigma_s[was_fused])
    assert 0.5 < ratio < 2.0
    # on this seed the detector slips half a pitch over a few sleepers at 30 km/h: the gate
    # keeps their camera centres, so no fused centre is worse than the camera's worst
    np.testing.assert_array_equal(fused.centre_times_s[~was_fused],
                                  camera.centre_times_s[~was_fused])
    assert np.max(np.abs(err_fused)) <= np.max(np.abs(err_camera))
    # the camera's agreement with the detector is measured on the camera centres
    assert fused.agreement.median_abs_time_error_s == camera.agreement.median_abs_time_error_s


def test_other_weightings_keep_the_camera_centres(jittery):
    path, rec = jittery
    camera = sleeper_centres(rec, path, ProcessOptions(fuse_passages=False))
    np.testing.assert_array_equal(camera.centre_times_s,
                                  camera.sync.camera_to_ldv(rec.camera_sleeper_times_s))
    for options in (ProcessOptions(weighting="centre"), ProcessOptions(weighting="paper"),
                    ProcessOptions(passage_check=False)):
        kept = sleeper_centres(rec, path, options)
        assert kept.time_sigma_s is None and kept.n_fused == 0
        np.testing.assert_array_equal(kept.centre_times_s, camera.centre_times_s)


def test_position_uncertainty_follows_the_fused_time_uncertainty(jittery):
    path, rec = jittery
    fused = sleeper_centres(rec, path, ProcessOptions())
    result = process_recording(path)
    frame = result.sleepers
    np.testing.assert_allclose(frame["time_s"], fused.centre_times_s)
    np.testing.assert_allclose(frame["position_uncertainty_m"],
                               fused.speeds_m_s * fused.time_sigma_s)
    camera = process_recording(path, options={"fuse_passages": False}).sleepers
    assert (frame["position_uncertainty_m"].median()
            < 0.5 * camera["position_uncertainty_m"].median())
