"""The study's answer in words: one computation for terminal and report (issue 14, items 2-4)."""

from __future__ import annotations

import html
import re

import numpy as np
import pandas as pd
import pytest

from railldv.config import load_config
from railldv.report.study import build_report
from railldv.studies import analysis, quick_settings
from railldv.studies.findings import (
    linearity_finding,
    optimum_finding,
    snr_shape_finding,
    study_findings,
)
from railldv.studies.runner import StudyResult, paper_table1

# median true SNR of the quick study on vtrack at 2, 4, 10, 20 km/h (a dip, no interior peak)
QUICK_SPEEDS = (2.0, 4.0, 10.0, 20.0)
QUICK_SNR_DB = (-2.4, -5.7, -7.3, -7.0)


def _summary(speeds, snr_db):
    return pd.DataFrame({"speed_kmh": speeds, "snr_db_median": snr_db})


def _study(speeds=QUICK_SPEEDS, snr_db=QUICK_SNR_DB, n_sleepers=9) -> StudyResult:
    rng = np.random.default_rng(3)
    snr = pd.DataFrame([
        {"speed_kmh": v, "sleeper": k, "seed": 0, "n_samples": 100,
         "rms_vibration_full_m_s": 1e-3 * (1 + 0.1 * v),
         "rms_vibration_ldv_m_s": 1e-3 * (1 + 0.1 * v),
         "rms_noise_m_s": 3.6e-4 * v * (1 + 0.01 * rng.standard_normal()),
         "snr_db": s + 0.01 * rng.standard_normal(), "snr_estimated_db": s + 1.0}
        for v, s in zip(speeds, snr_db, strict=True) for k in range(n_sleepers)])
    perf_rows = pd.DataFrame([
        {"speed_kmh": v, "seed": 0, "sleeper": k, "method": m, "vibration_corr": 0.9,
         "noise_corr": 0.95, "vibration_rms_error_m_s": 1e-4, "noise_rms_error_m_s": 1e-4}
        for v in speeds for k in range(n_sleepers) for m in ("separation", "raw")])
    performance = analysis.performance_table(perf_rows)
    summary = analysis.snr_summary(snr)
    x = summary["speed_kmh"].to_numpy()
    return StudyResult(
        performance_rows=perf_rows, performance=performance, tuning_rows=pd.DataFrame(),
        tuning=pd.DataFrame(), snr=snr, snr_summary=summary,
        paper_comparison=analysis.compare_with_paper(performance, paper_table1()),
        recommendation=None, optimum=analysis.optimal_speed(snr, n_boot=50),
        noise_linearity=analysis.linear_fit(x, summary["rms_noise_m_s_mean"].to_numpy()),
        snr_extrema=analysis.local_extrema(x, summary["snr_db_median"].to_numpy()))


def test_the_snr_shape_is_a_sentence_not_python_values():
    text = snr_shape_finding(_summary(QUICK_SPEEDS, QUICK_SNR_DB)).text
    assert "local minimum at 10 km/h" in text
    assert "no local maximum in 2–20 km/h" in text
    assert not re.search(r"\[|\]|none|None|10\.0", text)


def test_the_best_speed_above_the_dip_says_it_is_the_highest_tested():
    text = snr_shape_finding(_summary(QUICK_SPEEDS, QUICK_SNR_DB)).text
    assert "best above the first dip (10 km/h): 20 km/h (the highest speed tested)" in text
    interior = snr_shape_finding(_summary((2, 4, 6, 8, 10), (-1, -5, -3, -4, -6))).text
    assert "local maximum at 6 km/h" in interior and "highest speed tested" not in interior


def test_terminal_summary_and_report_show_the_same_findings(capsys):
    from railldv.cli.study_cmd import _print_summary

    settings = quick_settings()
    result = _study()
    findings = study_findings(result, settings)
    _print_summary(result, settings, __import__("pathlib").Path("out"))
    terminal = " ".join(capsys.readouterr().out.replace("│", " ").split())
    page = html.unescape(build_report(result, load_config("vtrack"), settings).render())
    page = " ".join(re.sub(r"<[^>]+>", " ", page).split())
    for finding in findings:
        words = " ".join(finding.text.split())
        assert words in terminal, finding.label
        assert words[1:] in page, finding.label  # the report capitalises a sentence's start
    assert "maxima at none" not in page and "[10.0]" not in page


@pytest.mark.parametrize("speed, words", [(2.0, "the lowest speed tested"),
                                          (20.0, "the highest speed tested"),
                                          (10.0, None)])
def test_an_optimum_at_the_edge_of_the_tested_speeds_says_so(speed, words):
    opt = analysis.OptimalSpeed(optimal_speed_kmh=speed, median_snr_db=-2.4, band_low_kmh=2.0,
                                band_high_kmh=20.0, band_level=0.9,
                                bootstrap_share_at_optimum=0.5)
    text = optimum_finding(opt, QUICK_SPEEDS, n_sleepers=9, n_seeds=1).text
    if words is None:
        assert "tested" not in text.split(";")[0]
    else:
        assert words in text
    assert "band 2–20 km/h over 9 sleepers × 1 seed" in text


def test_a_band_of_one_speed_is_not_shown_as_a_range():
    opt = analysis.OptimalSpeed(optimal_speed_kmh=2.0, median_snr_db=-2.4, band_low_kmh=2.0,
                                band_high_kmh=2.0, band_level=0.9,
                                bootstrap_share_at_optimum=1.0)
    text = optimum_finding(opt, QUICK_SPEEDS, n_sleepers=9, n_seeds=1).text
    assert "2–2" not in text and "2 km/h alone (100 % of the resamples" in text


def test_a_line_through_two_speeds_gives_no_r2():
    two = linearity_finding(analysis.linear_fit(np.array([2.0, 20.0]), np.array([1.0, 7.0])))
    assert "R² =" not in two.text and "through 2 speeds fits exactly" in two.text
    four = linearity_finding(analysis.linear_fit(np.array(QUICK_SPEEDS),
                                                 np.array([0.9, 1.8, 4.1, 7.2])))
    assert re.search(r"R² = 0\.99\d over 4 speeds", four.text)


def test_the_key_box_holds_speed_and_setting_together():
    settings = quick_settings()
    page = build_report(_study(), load_config("vtrack"), settings).render()
    key = re.search(r'<p class="key">(.*?)</p>', page).group(1)
    assert key.startswith("Optimal speed: 2 km/h") and "separation setting:" in key
