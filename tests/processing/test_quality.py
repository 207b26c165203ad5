"""Quality flags per sleeper, and the lab/field presets that issue 6 relies on."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.config import load_config
from railldv.processing import SyncWarning, plan_segments, synchronise
from railldv.processing.quality import near_reference_mask, sleeper_flags
from railldv.results import QualityFlag, flag_names


def test_flags_follow_the_plan_and_the_pipeline_observations():
    fs, n = 10_000.0, 30_000
    centres = np.array([0.01, 1.0, 1.5, 2.0, 2.99])
    speeds = np.array([5.0, 5.0, 300.0, 5.0, 5.0])  # 300 m/s: 0.22 m in 7 samples -> short
    plan = plan_segments(centres, speeds, fs_hz=fs, n_samples=n, sleeper_width_m=0.22,
                         sleeper_spacing_m=0.6)
    failed = np.zeros(plan.valid.shape, bool)
    failed[3, 2] = True
    failed[1, :] = True
    flags = sleeper_flags(plan, snr_db=np.array([3.0, np.nan, 1.0, -2.0, 4.0]),
                          speed_jump=np.array([False, False, True, False, False]),
                          failed_segments=failed,
                          near_reference=np.array([True, False, False, False, False]),
                          low_snr_db=0.0,
                          vibration_se=np.array([0.1, np.nan, np.nan, 0.5, 0.49]),
                          max_vibration_se=0.5)
    f = QualityFlag
    assert flags[0] == f.EDGE | f.NEAR_REFERENCE
    assert flags[1] == f.SEPARATION_FAILED | f.NO_RESULT
    assert flags[2] == f.SHORT_SEGMENT | f.NO_RESULT | f.SPEED_JUMP
    assert flags[3] == f.SEPARATION_FAILED | f.LOW_SNR | f.UNCERTAIN_VIBRATION  # 0.5 >= 0.5
    assert flags[4] == f.EDGE
    assert flag_names(flags[2]) == "SHORT_SEGMENT|SPEED_JUMP|NO_RESULT"
    assert flag_names(0) == ""
    with pytest.warns(SyncWarning):
        bad_sync = synchronise(np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.1, 2.0]))
    assert np.all(sleeper_flags(plan, sync=bad_sync) & f.SYNC_RESIDUAL)


def test_near_reference_is_within_one_spacing():
    centres = np.array([0.0, 0.1, 0.3, 0.5, 0.7, 1.0])
    mask = near_reference_mask(centres, np.full(6, 2.5), np.array([0.5, 5.0]), 0.6)
    assert mask.tolist() == [False, False, True, True, True, False]  # |dt| 2.5 m/s <= 0.6 m


def test_lab_and_field_presets_use_the_papers_settings():
    for name, band in (("vtrack-lab", (50.0, 1500.0)), ("ballasted", (80.0, 300.0))):
        sep = load_config(name).separation
        assert (sep.f_low_hz, sep.f_high_hz) == band  # Step 3: Sections 3.3 and 4
        # Steps 1-2 as in Sections 3.2-3.3 for the lab and the field alike.
        assert (sep.spike_percent, sep.ar_order, sep.diff_order, sep.ma_order) == (25, 20, 1, 1)
    assert load_config("ballasted").track.sleeper_width_m < 0.6
