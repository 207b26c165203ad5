"""The pieces compose as the processing pipeline will call them (separation stubbed by RMS)."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.io import read_recording, write_recording
from railldv.processing import (
    combine_segment_results,
    interval_outliers,
    iter_sleeper_segments,
    plan_segments,
    sleeper_speeds_kmh,
    sleeper_speeds_m_s,
    synchronise,
)
from railldv.processing.quality import near_reference_mask, sleeper_flags
from railldv.results import read_sleepers, sleeper_table
from railldv.runs.outputs import save_results


def test_recording_to_results_table(tmp_path, make_recording):
    rec = make_recording(fs_hz=10_000.0, duration_s=8.0, offset_s=0.3, drift=200e-6,
                         extras=False)
    path = write_recording(tmp_path / "run.h5", rec)
    rec = read_recording(path)  # lazy
    sync = synchronise(rec.camera_reference_times_s, rec.ldv_reference_times_s)
    centres = sync.camera_to_ldv(rec.camera_sleeper_times_s)
    truth = np.asarray(rec.truth["ldv_sleeper_times_s"][:])
    assert np.max(np.abs(centres - truth)) < 1e-6
    speeds = sleeper_speeds_m_s(centres, rec.track.sleeper_spacing_m)
    # The synthetic train accelerates 15 -> 25 km/h over the 8 s: speed at t is 15 + 10 t / 8.
    np.testing.assert_allclose(sleeper_speeds_kmh(centres, rec.track.sleeper_spacing_m),
                               15 + 10 * truth / 8.0, rtol=0.02)
    ldv = rec.ldv_velocity
    plan = plan_segments(centres, speeds, fs_hz=ldv.fs_hz, n_samples=ldv.n_samples,
                         t0_s=ldv.t0_s, sleeper_width_m=rec.track.sleeper_width_m,
                         sleeper_spacing_m=rec.track.sleeper_spacing_m)
    rms_vib = np.full(plan.valid.shape, np.nan)
    rms_noise = np.full(plan.valid.shape, np.nan)
    for i in range(plan.n_sleepers):
        for k, _, samples in iter_sleeper_segments(ldv, plan, i):
            x = samples.astype(float)
            rms_vib[i, k] = np.sqrt(np.mean(x**2))
            # the stub's "noise": the RMS of the first differences over sqrt(2), which for
            # white noise is its RMS again and for a smooth signal far less
            rms_noise[i, k] = np.sqrt(np.mean(np.diff(x) ** 2) / 2)
    metrics = combine_segment_results(plan.weights, rms_vib, rms_noise)
    # The test signal is white noise of 1 mm/s RMS; every sleeper sees that, so the
    # white-noise "SNR" is 0 dB within the sampling error of ~400-sample segments.
    np.testing.assert_allclose(metrics.rms_vibration, 1e-3, rtol=0.1)
    assert np.all(np.abs(metrics.snr_db) < 1.0)
    # the combination is the weighted mean over the valid segments, computed here
    ok = plan.valid
    brute = np.array([np.sum(plan.weights[i, ok[i]] * rms_vib[i, ok[i]])
                      / np.sum(plan.weights[i, ok[i]]) for i in range(plan.n_sleepers)])
    np.testing.assert_allclose(metrics.rms_vibration, brute, rtol=1e-12)
    np.testing.assert_array_equal(metrics.n_segments, ok.sum(axis=1))
    near = near_reference_mask(centres, speeds, rec.ldv_reference_times_s,
                               rec.track.sleeper_spacing_m)
    flags = sleeper_flags(plan, snr_db=metrics.snr_db, speed_jump=interval_outliers(centres),
                          sync=sync, near_reference=near)
    frame = sleeper_table(rec.recording_id, np.arange(plan.n_sleepers), time_s=centres,
                          speed_kmh=speeds * 3.6, rms_vibration_m_s=metrics.rms_vibration,
                          rms_noise_m_s=metrics.rms_noise, snr_db=metrics.snr_db,
                          dominant_frequency_hz=np.full(plan.n_sleepers, np.nan), flags=flags,
                          n_segments=metrics.n_segments,
                          segment_duration_s=plan.segment_duration_s)
    run = save_results(frame, out_dir=tmp_path / "out", db_path=tmp_path / "r.duckdb",
                       source_path=path, config_toml="preset = 'ballasted'\n")
    assert run.status == "complete"
    back = read_sleepers(tmp_path / "r.duckdb")
    assert len(back) == plan.n_sleepers
    assert back["flag_names"].str.contains("NEAR_REFERENCE").sum() >= 4
    assert back["time_s"].to_numpy() == pytest.approx(centres)
