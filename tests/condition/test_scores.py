"""Anomaly scores: false flags at the promised rate, reasons, uncertainty, runs, speed."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from railldv.condition import ConditionSettings, assess_runs
from railldv.condition.features import _robust_line, run_features
from railldv.condition.scores import binned_scale

sys.path.insert(0, str(Path(__file__).parent))
from _runs import BANDS, line_truth, run_results, run_table


@pytest.mark.parametrize(("null", "n_runs"), [("normal", 1), ("normal", 2),
                                             ("student-fit", 2)])
def test_sound_line_is_flagged_at_the_promised_rate(null, n_runs):
    """20 000 sound sleepers, alpha = 1 %: the flagged share is alpha or (Sidak) below it."""
    truth = line_truth(20_000, seed=3)
    runs = [run_results(run_table(truth, seed=10 + r)) for r in range(n_runs)]
    alpha = 0.01
    result = assess_runs(runs, ConditionSettings(false_flag_rate=alpha, null=null))
    rate = result.table["flagged"].mean()
    sd = np.sqrt(alpha * (1 - alpha) / 20_000)
    assert rate < alpha + 4 * sd  # never more than promised
    assert rate > 0.3 * alpha  # and the threshold is not wildly conservative either
    # the p-values of sound sleepers are (super-)uniform
    p = result.table["p_value"].to_numpy()
    assert np.mean(p < 0.1) < 0.1 + 4 * np.sqrt(0.09 / 20_000)


def test_heavy_tailed_sound_line_keeps_the_promise_only_with_the_student_null():
    """Measurement noise from a t with 4 degrees of freedom: the normal null flags far
    more than alpha, a Student null fitted to the line no more."""
    truth = line_truth(20_000, seed=4, scatter_db=0.3)
    frame = run_table(truth, seed=5, noise_db=0.0)
    rng = np.random.default_rng(6)
    heavy = stats.t.rvs(4, size=(len(frame), 1 + len(BANDS)), random_state=rng)
    frame["rms_vibration_m_s"] *= 10 ** (heavy[:, 0] / 20)
    for k, band in enumerate(BANDS):
        frame[band] += heavy[:, 1 + k]
    alpha = 0.01
    normal = assess_runs([run_results(frame)], ConditionSettings(null="normal"))
    student = assess_runs([run_results(frame)], ConditionSettings(null="student-fit"))
    assert normal.table["flagged"].mean() > 1.5 * alpha
    assert student.table["flagged"].mean() < alpha + 4 * np.sqrt(alpha / 20_000)


def test_an_injected_anomaly_is_flagged_with_its_reason_and_its_runs():
    truth = line_truth(300, seed=4)
    truth["level_db"][150] += 8.0
    runs = [run_results(run_table(truth, seed=s)) for s in (1, 2)]
    table = assess_runs(runs).table
    row = table.loc[table["chainage_m"].sub(150 * 0.6).abs().idxmin()]
    assert row["flagged"]
    assert table["anomaly_score"].idxmax() == row.name
    assert "vibration" in row["reason"] and "above neighbours" in row["reason"]
    assert "seen in 2 of 2 runs" in row["reason"]
    # the difference to the neighbours is the injected 8 dB (within the scatter)
    assert row["diff_vibration_db"] == pytest.approx(8.0, abs=2.0)
    assert table["flagged"].sum() <= 3


def test_a_lower_level_is_as_anomalous_as_a_higher_one():
    truth = line_truth(300, seed=5)
    truth["level_db"][100] += 9.0
    truth["level_db"][200] -= 9.0
    table = assess_runs([run_results(run_table(truth, seed=1, noise_db=0.3))]).table
    assert table.loc[100, "flagged"] and table.loc[200, "flagged"]
    assert "below neighbours" in table.loc[200, "reason"]
    assert table.loc[100, "z_vibration_db"] > 0 > table.loc[200, "z_vibration_db"]


def test_a_low_snr_sleeper_gets_a_wide_uncertainty_not_a_flag():
    """Sleepers measured 20 dB worse scatter 10x more: the same deviation is then normal."""
    n = 400
    truth = line_truth(n, seed=6)
    snr = np.full(n, -10.0)
    snr[::4] = -30.0  # every fourth sleeper measured badly
    frame = run_table(truth, seed=2, snr_db=snr, noise_db=0.5)
    result = assess_runs([run_results(frame)])
    table = result.table
    low = snr < -20
    assert table.loc[low, "vibration_uncertainty_db"].median() > \
        3 * table.loc[~low, "vibration_uncertainty_db"].median()
    assert table.loc[low, "flagged"].mean() <= 0.01
    # a naive score sees the noisy sleepers as the anomalies
    naive_top = table.nlargest(20, "naive_rms_score").index
    assert low[naive_top].mean() > 0.8


def test_binned_scale_follows_the_noise_and_only_falls_with_snr():
    rng = np.random.default_rng(0)
    snr = rng.uniform(-30, 0, 4000)
    sigma = 10 ** (-snr / 20) / 10
    residual = sigma * rng.standard_normal(4000)
    est = binned_scale(residual, snr, ConditionSettings(calibration_bins=8), increasing=False)
    order = np.argsort(snr)
    assert np.all(np.diff(est[order]) <= 1e-12)
    mid = (snr > -20) & (snr < -10)
    assert np.median(est[mid] / sigma[mid]) == pytest.approx(1.0, rel=0.35)


def test_speed_dependence_is_learnt_and_removed():
    n = 600
    truth = line_truth(n, seed=7)
    speed = np.linspace(8, 30, n)
    frame = run_table(truth, seed=3, speed_kmh=speed, speed_exponent=1.5)
    features = run_features(run_results(frame))
    slope = features.speed_slopes[features.names.index("vibration_db")]
    assert slope == pytest.approx(30.0, rel=0.1)  # 20 x 1.5 dB per decade of speed
    level = features.values[:, features.names.index("vibration_db")]
    assert abs(stats.pearsonr(np.log(speed), level)[0]) < 0.1


def test_robust_line_ignores_outliers():
    x = np.linspace(0, 1, 200)
    y = 2 + 3 * x
    y[::10] += 50
    a, b = _robust_line(x, y)
    assert (a, b) == pytest.approx((2.0, 3.0), abs=1e-6)
