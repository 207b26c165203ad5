"""Study aggregation on constructed tables with known answers."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from railldv.errors import InvalidParameterError
from railldv.studies.analysis import (
    RecoveryPeak,
    SnrExtrema,
    compare_with_paper,
    linear_fit,
    local_extrema,
    optimal_speed,
    performance_table,
    recommend_setting,
    recovery_peak,
    tuning_table,
)
from railldv.studies.settings import StudySettings, middle_sleepers, parse_speeds


def test_parse_speeds():
    assert parse_speeds("1:20:1") == tuple(float(v) for v in range(1, 21))
    assert parse_speeds("2:10:4") == (2.0, 6.0, 10.0)
    assert parse_speeds("0.5:1.5:0.5") == (0.5, 1.0, 1.5)
    assert parse_speeds("2,4,8") == (2.0, 4.0, 8.0)
    with pytest.raises(InvalidParameterError, match="start <= stop"):
        parse_speeds("5:1:1")
    for bad in ("", "a,b", "0,2", "-1:5:1", "5:1:1", "1:5:0", "1:2:3:4"):
        with pytest.raises(InvalidParameterError):
            parse_speeds(bad)


def test_settings_validation_and_middle_sleepers():
    with pytest.raises(ValueError, match="empty"):
        StudySettings(speeds_kmh=())
    with pytest.raises(ValueError, match="> 0"):
        StudySettings(speeds_kmh=(2.0, 0.0))
    assert middle_sleepers(25, 9) == list(range(8, 17))
    assert middle_sleepers(25, 1) == [12]
    with pytest.raises(InvalidParameterError, match="only 25"):
        middle_sleepers(25, 30)


def _rows():
    rng = np.random.default_rng(1)
    records = []
    for speed in (2.0, 4.0):
        for sleeper in range(5):
            for method, level in (("separation", 0.9), ("raw", 0.3)):
                records.append({
                    "speed_kmh": speed, "seed": 0, "sleeper": sleeper, "method": method,
                    "vibration_corr": level + 0.01 * sleeper, "noise_corr": level,
                    "vibration_rms_error_m_s": rng.random(), "noise_rms_error_m_s": 1.0,
                })
    return pd.DataFrame(records)


def test_performance_table_means_and_stds():
    table = performance_table(_rows())
    sep2 = table[(table.method == "separation") & (table.speed_kmh == 2.0)].iloc[0]
    assert sep2.vibration_corr_mean == pytest.approx(0.92)
    assert sep2.vibration_corr_std == pytest.approx(np.std([0.9, 0.91, 0.92, 0.93, 0.94], ddof=1))
    assert sep2.noise_corr_std == pytest.approx(0.0)
    assert sep2.n_segments == 5
    for col in ("speed_kmh", "vibration_corr_mean", "vibration_corr_std", "noise_corr_mean",
                "noise_corr_std", "vibration_rms_error_m_s_mean", "noise_rms_error_m_s_mean",
                "method"):
        assert col in table.columns
    paper = pd.DataFrame({"speed_kmh": [2.0, 6.0], "vibration_corr_mean": [0.882, 0.8],
                          "vibration_corr_std": [0.04, 0.03], "noise_corr_mean": [0.943, 0.9],
                          "noise_corr_std": [0.02, 0.01]})
    cmp = compare_with_paper(table, paper)
    assert list(cmp.speed_kmh) == [2.0]
    assert cmp.vibration_corr_delta.iloc[0] == pytest.approx(0.92 - 0.882)


def test_recommendation_respects_the_budget():
    records = []
    for p, score, cost in ((5, 0.80, 1.0), (20, 0.85, 2.0), (40, 0.86, 10.0)):
        records.append({"sweep": "ar_order", "spike_percent": 25.0, "ar_order": p,
                        "vibration_corr": score, "noise_corr": score, "vibration_rms_error_m_s": 0,
                        "noise_rms_error_m_s": 0, "cpu_time_s": cost})
    tuning = tuning_table(pd.DataFrame(records))
    assert recommend_setting(tuning, budget_factor=2.0).ar_order == 20
    assert recommend_setting(tuning, budget_factor=5.0).ar_order == 40
    assert recommend_setting(tuning, budget_factor=0.5).ar_order == 5
    # Within the tolerance the cheaper setting wins: 0.86 vs 0.85 is not worth 5x the cost.
    assert recommend_setting(tuning, budget_factor=5.0, score_tolerance=0.02).ar_order == 20


def test_linear_fit_and_extrema():
    x = np.arange(1.0, 11.0)
    fit = linear_fit(x, 3.0 + 2.0 * x)
    assert fit.slope == pytest.approx(2.0) and fit.r2 == pytest.approx(1.0)
    noisy = linear_fit(x, np.array([1, -1] * 5, float))
    assert noisy.r2 < 0.1
    y = np.array([5, 3, 2, 4, 6, 7, 6, 5], float)
    ext = local_extrema(np.arange(8.0), y)
    assert ext == SnrExtrema(minima_kmh=(2.0,), maxima_kmh=(5.0,))
    summary = pd.DataFrame({"speed_kmh": np.arange(8.0), "snr_db_median": y})
    assert recovery_peak(summary) == RecoveryPeak(minimum_kmh=2.0, peak_kmh=5.0, peak_db=7.0)
    assert recovery_peak(summary.assign(snr_db_median=np.arange(8.0))) is None


def test_optimal_speed_finds_peak_with_band():
    rng = np.random.default_rng(0)
    records = [
        {"speed_kmh": v, "sleeper": s, "snr_db": -((v - 12.0) / 4) ** 2 + rng.normal(0, 0.2)}
        for v in np.arange(2.0, 21.0, 2.0) for s in range(9)
    ]
    result = optimal_speed(pd.DataFrame(records), n_boot=200, seed=3)
    assert result.optimal_speed_kmh == 12.0
    assert result.band_low_kmh <= 12.0 <= result.band_high_kmh
    assert 10.0 <= result.band_low_kmh and result.band_high_kmh <= 14.0
    again = optimal_speed(pd.DataFrame(records), n_boot=200, seed=3)
    assert again == result
