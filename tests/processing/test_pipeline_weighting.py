"""Offset weighting and LDV self-vibration, end to end through the separation."""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np
import pytest
from _pipeline_data import SHORT, built

from railldv.config import load_config
from railldv.io import write_recording
from railldv.processing.blocks import RecordingReader
from railldv.processing.pipeline import process_recording
from railldv.separation.filters import band_pass
from railldv.synthetic.simple import simple_field_recording

SLEEPER = 6
BURST_OFFSET_M = 0.42  # towards the next sleeper: only the two outermost segments reach it


@pytest.fixture(scope="module")
def clean_and_burst(tmp_path_factory):
    folder = tmp_path_factory.mktemp("burst")
    path, rec = built(SHORT, folder)
    burst = folder / "burst.h5"
    centre = float(rec.truth["ldv_sleeper_times_s"][SLEEPER])
    speed = float(rec.truth["speed_kmh"][SLEEPER]) / 3.6
    fs = rec.ldv_velocity.fs_hz
    lo = round((centre + (BURST_OFFSET_M - 0.01) / speed) * fs)
    hi = round((centre + (BURST_OFFSET_M + 0.01) / speed) * fs)
    with h5py.File(path, "r") as f:
        ldv = f["ldv/velocity"][:]
    # Large alternating spikes on every third sample over 2 cm of track.
    ldv[lo:hi:3] += 0.3 * np.where(np.arange(len(ldv[lo:hi:3])) % 2, 1.0, -1.0)
    write_recording(burst, dataclasses.replace(rec, ldv_velocity=dataclasses.replace(
        rec.ldv_velocity, data=ldv)))
    return path, burst


def test_off_centre_spike_burst_barely_moves_the_sleeper(clean_and_burst):
    clean_path, burst_path = clean_and_burst
    clean = process_recording(clean_path, "ballasted", weighting="paper")
    burst = process_recording(burst_path, "ballasted", weighting="paper")
    weights = clean.plan.weights[SLEEPER]
    hit = np.array([7, 8])  # offsets 0.36 and 0.48 m reach 0.42 m (segments are 0.22 m long)
    untouched = np.setdiff1d(np.arange(9), hit)
    np.testing.assert_array_equal(burst.segment_rms_noise[SLEEPER, untouched],
                                  clean.segment_rms_noise[SLEEPER, untouched])
    assert np.all(burst.segment_rms_noise[SLEEPER, hit]
                  > 3 * clean.segment_rms_noise[SLEEPER, hit])
    assert weights[hit].sum() < 0.07  # the Gaussian gives the outer segments little weight

    def seg_snr(result):
        return 20 * np.log10(result.segment_rms_vibration[SLEEPER]
                             / result.segment_rms_noise[SLEEPER])

    drop_segments = seg_snr(clean)[hit] - seg_snr(burst)[hit]
    assert np.all(drop_segments > 8.0)
    before = clean.sleepers.loc[SLEEPER]
    after = burst.sleepers.loc[SLEEPER]
    # The SNR (weighted in dB) moves by about a dB (measured -0.9 dB) while the two
    # segments that see the burst lose more than 8 dB; the noise RMS (weighted linearly)
    # by the weight share times the segments' rise (measured +33 %).
    assert abs(after["snr_db"] - before["snr_db"]) < 1.5
    noise_rise = after["rms_noise_m_s"] / before["rms_noise_m_s"] - 1
    assert noise_rise < 0.5
    # An unweighted mean over the nine segments would move several times as much.
    plain_snr = np.mean(seg_snr(clean)) - np.mean(seg_snr(burst))
    assert plain_snr > 3 * abs(after["snr_db"] - before["snr_db"])
    plain_noise = (np.mean(burst.segment_rms_noise[SLEEPER])
                   / np.mean(clean.segment_rms_noise[SLEEPER]) - 1)
    assert plain_noise > 3 * noise_rise
    # The centre-only cut does not see the burst at all.
    centre_clean = process_recording(clean_path, "ballasted", weighting="centre")
    centre_burst = process_recording(burst_path, "ballasted", weighting="centre")
    assert centre_burst.sleepers.loc[SLEEPER, "snr_db"] == centre_clean.sleepers.loc[
        SLEEPER, "snr_db"]


def test_body_vibration_is_removed_before_separation(tmp_path):
    spec = dataclasses.replace(SHORT, n_sleepers=6, recording_id="body")
    with_body = write_recording(tmp_path / "body.h5", simple_field_recording(spec))
    without = write_recording(tmp_path / "none.h5", simple_field_recording(
        dataclasses.replace(spec, body_vibration=False)))
    params = load_config("ballasted").separation
    with RecordingReader(with_body, body_highpass_hz=20.0) as body_reader, \
            RecordingReader(without) as plain_reader:
        n = plain_reader.ldv.shape[0]
        lo, hi = n // 3, n // 3 + 20_000
        corrected, covered = body_reader.ldv_span(lo, hi, body_correction=True)
        raw, _ = body_reader.ldv_span(lo, hi, body_correction=False)
        reference, _ = plain_reader.ldv_span(lo, hi, body_correction=False)
    assert covered
    fs = 100e3

    def in_band_rms(x):
        band = band_pass(x, fs, params.f_low_hz, params.f_high_hz, params.filter_order)
        return float(np.sqrt(np.mean(band[2000:-2000] ** 2)))

    body_in_band = in_band_rms(raw - reference)  # the 135 Hz and part of the 47 Hz component
    assert body_in_band > 3e-4
    assert in_band_rms(corrected - reference) < 0.03 * body_in_band
    on = process_recording(with_body, "ballasted")
    off = process_recording(with_body, "ballasted", options={"body_correction": "off"})
    assert on.summary.body_correction.used is True
    assert off.summary.body_correction.used is False
    assert not np.array_equal(on.sleepers["rms_vibration_m_s"], off.sleepers["rms_vibration_m_s"])
    none = process_recording(without, "ballasted")
    assert none.summary.body_correction.used is False
