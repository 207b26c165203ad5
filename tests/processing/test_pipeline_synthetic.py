"""``railldv synth-recording`` (track dynamics + speckle + clocks) and the pipeline on it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import spearmanr

import railldv
from railldv.io import read_recording
from railldv.processing.pipeline import process_recording

N, LO, HI, SEED = 24, 12.0, 24.0, 5


@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth") / "synth.h5"
    proc = subprocess.run(
        [sys.executable, "-m", "railldv", "synth-recording", "--sleepers", str(N), "--speeds",
         f"{LO:g}:{HI:g}", "--sim-speeds", "2", "--seed", str(SEED), "--out", str(out),
         "--jitter-ms", "0.4", "--reference-jitter-ms", "0.3", "--chainage-start-m", "1250",
         "--direction", "-1"],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert f"{out}: {N} sleepers" in proc.stdout
    assert out.with_suffix(".png").is_file()
    rec = read_recording(out, lazy=False)
    return out, rec, {k: np.asarray(v) for k, v in rec.truth.items()}


def test_truth_is_the_simulated_sleeper_velocity(synth):
    _, _, truth = synth
    assert list(np.unique(truth["simulated_speed_kmh"])) == [LO, HI]
    i = 3  # a sleeper whose nearest simulated speed is the lower one
    v_local = truth["speed_kmh"][i]
    assert truth["simulated_speed_kmh"][i] == LO
    run = railldv.simulate_track(railldv.load_config("ballasted"), LO, seed=SEED)
    j = int(truth["template_sleeper"][i])
    t_centre = np.interp(run.sleeper_positions[j], run.ldv_position, run.t)
    half = 0.22 / (v_local / 3.6) / 2
    window = np.abs(run.t - t_centre) <= half
    expected = (v_local / LO) * np.sqrt(np.mean(run.sleeper_velocity[window, run.column(j)] ** 2))
    assert truth["rms_vibration"][i] == pytest.approx(expected, rel=0.03)


def test_pipeline_on_the_simulated_recording(synth):
    path, rec, truth = synth
    result = process_recording(path, "ballasted")
    frame = result.sleepers
    assert len(frame) == N
    # The knobs reach the file: clock jitter, and the run's place on the line.
    assert rec.truth_attrs["camera_jitter_s"] == 4e-4
    assert rec.truth_attrs["reference_jitter_s"] == 3e-4
    np.testing.assert_allclose(frame["chainage_m"], 1250 - 0.6 * np.arange(N))
    # 0.4 ms of detection jitter: every centre within 5 sigma (the clock fit adds less).
    assert np.max(np.abs(frame["time_s"] - truth["ldv_sleeper_times_s"])) < 2e-3
    assert np.max(np.abs(frame["speed_kmh"] / truth["speed_kmh"] - 1)) < 0.02
    cam = np.asarray(rec.camera_sleeper_times_s)
    attrs = rec.truth_attrs
    true_map = attrs["clock_offset_s"] + (1 + attrs["clock_drift"]) * cam
    assert np.max(np.abs(result.sync.camera_to_ldv(cam) - true_map)) < 1e-3
    assert result.summary.body_correction.used is True
    # The default (adaptive) weighting measures the sleeper's surface: its noise follows
    # the surface truth sleeper by sleeper (measured rho 0.96), its vibration less (0.46
    # with the centres fused with the LDV-found passages, the default; 0.61 on the camera
    # centres alone, process.fuse_passages = false; 0.43 with process.window_margin_factor
    # = 1): at this SNR the vibration x2 of a sleeper is mostly the speckle noise left in
    # 80-300 Hz, and which of it a window holds changes with a few millimetres of window
    # (over 24 sleepers rho has a standard error of about 0.2; the held-out SNR tables of
    # docs/processing.md are the evidence on the weighting).
    assert spearmanr(frame["rms_noise_m_s"], truth["rms_noise_surface"]).statistic > 0.9
    assert spearmanr(frame["rms_vibration_m_s"], truth["rms_vibration_surface"]).statistic > 0.4
    # The true SNR on the surface is -15 to -11 dB here (the simulated sleeper moves ~1 mm/s
    # under 4-7 mm/s of speckle noise). The estimate is of the band [f_L, f_H]: it reads
    # 5.0 dB below the full-band truth (the motion outside the band) and 3.3 dB above the
    # in-band one (speckle left in the band; without the Wiener filter -4.0 and +4.1 dB;
    # docs/processing.md, "Measured: SNR error against the sleeper-surface truth"). The
    # paper's weighting reads another 1.3 dB lower: its outer segments are on the ballast.
    error = np.median(frame["snr_db"] - truth["snr_db_surface"])
    assert -7.0 < error < -3.0
    assert 0.0 < np.median(frame["snr_db"] - truth["snr_db_surface_band"]) < 5.0
    paper = process_recording(path, "ballasted", weighting="paper").sleepers
    assert np.median(paper["snr_db"] - truth["snr_db_surface"]) < error - 0.5
    # The camera-free check (track-dynamics recording: an independent generator) agrees.
    passages = result.summary.passages
    assert passages.source == "camera" and passages.used_signal_level
    assert passages.camera_found_fraction >= 0.97 and passages.camera_extra == 0
    assert passages.median_abs_time_difference_s < 5e-3
    assert passages.median_abs_speed_difference < 0.03


def test_synth_recording_without_camera_processes_camera_free(tmp_path):
    out = tmp_path / "free.h5"
    proc = subprocess.run(
        [sys.executable, "-m", "railldv", "synth-recording", "--sleepers", "14", "--speeds",
         "10:20", "--sim-speeds", "1", "--seed", "8", "--no-camera", "--profile", "ramp",
         "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "no camera, signal level" in proc.stdout
    rec = read_recording(out, lazy=False)
    assert not rec.has_camera and rec.signal_level is not None
    speed = np.asarray(rec.truth["speed_kmh"])
    assert speed[0] == pytest.approx(10.0) and speed[-1] == pytest.approx(20.0)
    assert np.all(np.diff(speed) > 0)  # ramp: accelerating throughout
    result = process_recording(out, "ballasted")
    assert result.summary.mode == "field (camera-free)"
    t = result.sleepers["time_s"].to_numpy()
    true_t = np.asarray(rec.truth["ldv_sleeper_times_s"])
    err = np.min(np.abs(t[:, None] - true_t[None, :]), axis=0)
    assert np.mean(err < 0.25 * np.gradient(true_t)) >= 0.97
    assert np.median(err) < 5e-3
