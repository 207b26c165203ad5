"""The condition figures draw the table's numbers in the stated units."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import norm

from railldv.viz.condition import (
    plot_campaign,
    plot_condition_line,
    plot_flagged_features,
    score_threshold,
)


@pytest.fixture
def table() -> pd.DataFrame:
    n = 30
    rng = np.random.default_rng(0)
    frame = pd.DataFrame({"chainage_m": 0.6 * np.arange(n), "anomaly_score": rng.random(n),
                          "naive_rms_score": rng.random(n), "flagged": False})
    frame.loc[12, ["anomaly_score", "flagged"]] = [6.0, True]
    for name in ("vibration_db", "centroid_frequency", "dominant_frequency",
                 "shape_80_111hz", "shape_111_155hz"):
        frame[f"diff_{name}"] = 0.1 * rng.standard_normal(n)
    frame.loc[12, "diff_vibration_db"] = 5.0
    frame.loc[12, "diff_centroid_frequency"] = np.log(0.7)  # 30 % lower
    return frame


def test_threshold_is_the_two_sided_normal_quantile():
    assert score_threshold(1e-3) == pytest.approx(norm.isf(5e-4), rel=1e-12)


def test_line_figure_draws_the_scores_the_threshold_and_the_flags(table):
    fig = plot_condition_line(table, 3.29)
    ax = fig.axes[0]
    score_line = ax.lines[0]
    np.testing.assert_allclose(score_line.get_xdata(), table["chainage_m"])
    np.testing.assert_allclose(score_line.get_ydata(), table["anomaly_score"])
    assert any(np.allclose(line.get_ydata(), 3.29) for line in ax.lines[1:])
    offsets = ax.collections[0].get_offsets()
    np.testing.assert_allclose(offsets, [[12 * 0.6, 6.0]])
    assert ax.get_xlabel() == "chainage [m]" and "sigma" in ax.get_ylabel()
    assert any("7.2 m" in t.get_text() for t in ax.texts)


def test_features_figure_draws_differences_in_db_and_percent(table):
    features = ("vibration_db", "centroid_frequency", "dominant_frequency",
                "shape_80_111hz", "shape_111_155hz")
    fig = plot_flagged_features(table, features, neighbours=3)
    vib, centroid = fig.axes[0], fig.axes[1]
    heights = [p.get_height() for p in vib.patches]
    assert len(heights) == 7 and max(heights) == pytest.approx(5.0)
    centroid_heights = [p.get_height() for p in centroid.patches]
    assert min(centroid_heights) == pytest.approx(-30.0)
    assert "dB" in vib.get_ylabel() and centroid.get_ylabel() == "%"
    shape = fig.axes[3]
    assert shape.get_xscale() == "log" and len(shape.lines[0].get_xdata()) == 2


def test_campaign_figure_draws_auc_per_kind():
    rows = [{"speed_kmh": v, "n_runs": n, "method": m, "kind": "void", "auc": 0.5 + 0.01 * v,
             "top_k_recall": 0.4} for v in (10.0, 20.0) for n in (1, 2)
            for m in ("condition", "naive_rms")]
    fig = plot_campaign(pd.DataFrame(rows))
    solid = [line for line in fig.axes[0].lines if line.get_linestyle() == "-"]
    np.testing.assert_allclose(solid[0].get_ydata(), [0.6, 0.7])


def test_features_figure_leads_with_the_scored_quasi_static_velocity_in_mm_s(table):
    table = table.assign(diff_quasi_static_m_s=0.0, diff_passage_db=0.0)
    table.loc[12, ["diff_quasi_static_m_s", "diff_passage_db"]] = [-1.1e-3, -4.0]
    features = ("passage_db", "quasi_static_m_s", "vibration_db", "shape_80_111hz")
    fig = plot_flagged_features(table, features, neighbours=3)
    quasi, passage, vib = fig.axes[0], fig.axes[1], fig.axes[2]
    assert quasi.get_ylabel().endswith("mm/s") and passage.get_ylabel() == "dB"
    assert min(p.get_height() for p in quasi.patches) == pytest.approx(-1.1)
    assert min(p.get_height() for p in passage.patches) == pytest.approx(-4.0)
    assert max(p.get_height() for p in vib.patches) == pytest.approx(5.0)
    assert "quasi-static" in quasi.get_title()
