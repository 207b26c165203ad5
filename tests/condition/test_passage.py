"""The passage level and transfer features in the assessment: read, scored, explained."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

from railldv.condition import ConditionSettings, assess_runs, run_from_tables
from railldv.condition.features import raw_features

sys.path.insert(0, str(Path(__file__).parent))
from _runs import BANDS, line_truth, run_table

PASSAGE = ("ldv_80_111hz_db", "ldv_111_155hz_db", "ldv_155_216hz_db", "ldv_216_300hz_db")


def _run(frame, passage_db, tf_db=None):
    spectral = frame[["sleeper", "centroid_hz", *BANDS]]
    passage = frame[["sleeper"]].copy()
    for k, name in enumerate(PASSAGE):
        passage[name] = passage_db[:, k]
        if tf_db is not None:
            passage[name.replace("ldv_", "tf_")] = tf_db[:, k]
    return run_from_tables(frame.drop(columns=["centroid_hz", *BANDS]), 0.6, spectral, passage)


def _passage(n, seed, low_at=None, drop_db=0.0):
    rng = np.random.default_rng([seed, 7])
    levels = -80.0 + 0.5 * rng.standard_normal((n, len(PASSAGE)))
    if low_at is not None:
        levels[low_at] -= drop_db
    return levels


def test_passage_level_is_the_power_mean_of_its_bands():
    truth = line_truth(40, seed=1)
    frame = run_table(truth, seed=2)
    levels = np.tile([-60.0, -70.0, -70.0, np.nan], (40, 1))
    names, values = raw_features(_run(frame, levels, tf_db=levels - 50.0))
    expect = 10 * np.log10((1e-6 + 2e-7) / 3)
    assert values[0, names.index("passage_db")] == pytest.approx(expect, abs=1e-9)
    assert values[0, names.index("transfer_db")] == pytest.approx(expect - 50.0, abs=1e-9)


def test_a_quiet_sleeper_is_flagged_by_its_passage_level_with_a_reason():
    """A missing pad: its own vibration gone, the LDV level over it 6 dB below the others'."""
    n = 300
    truth = line_truth(n, seed=4)
    runs = [_run(run_table(truth, seed=s), _passage(n, s, low_at=150, drop_db=6.0))
            for s in (1, 2)]
    table = assess_runs(runs).table
    row = table.loc[table["chainage_m"].sub(150 * 0.6).abs().idxmin()]
    assert row["flagged"]
    assert table["anomaly_score"].idxmax() == row.name
    assert "LDV level over the pitch" in row["reason"] and "below neighbours" in row["reason"]
    assert row["diff_passage_db"] == pytest.approx(-6.0, abs=0.8)
    assert table["flagged"].sum() <= 3


def test_the_default_scores_the_passage_level_and_falls_back_without_it():
    settings = ConditionSettings()
    names = ("vibration_db", "centroid_frequency", "passage_db", "transfer_db")
    assert settings.scored_mask(names) == [False, False, True, False]
    assert settings.scored_mask((*names, "quasi_static_m_s")) == [False, False, True, False,
                                                                  True]
    assert settings.scored_mask(names[:2]) == [True, True]  # results from before
    every = ConditionSettings(scored=(), unscored=("transfer_db",))
    assert every.scored_mask(names) == [True, True, True, False]
    # a vibration anomaly is unseen by the passage-only default but seen by all features
    n = 300
    truth = line_truth(n, seed=4)
    truth["level_db"][150] += 8.0
    runs = [_run(run_table(truth, seed=s), _passage(n, s)) for s in (1, 2)]
    at = 150 * 0.6
    default = assess_runs(runs).table
    full = assess_runs(runs, ConditionSettings(scored=())).table
    pick = (default["chainage_m"] - at).abs().idxmin()
    assert not default.loc[pick, "flagged"]
    assert full.loc[(full["chainage_m"] - at).abs().idxmin(), "flagged"]


def _on_run(frame, on_db, off_db):
    """A run with on-sleeper and ballast levels (and no pitch levels)."""
    passage = frame[["sleeper"]].copy()
    for k, name in enumerate(PASSAGE):
        passage[name.replace("ldv_", "on_")] = on_db[:, k]
        passage[name.replace("ldv_", "off_")] = off_db[:, k]
    spectral = frame[["sleeper", "centroid_hz", *BANDS]]
    return run_from_tables(frame.drop(columns=["centroid_hz", *BANDS]), 0.6, spectral, passage)


def test_the_sleeper_level_weights_the_bands_where_the_sleepers_rise_above_the_noise():
    # noise -80 dB in every band (the ballast); the sleepers 3 dB above it in bands 0 and
    # 2 (S = N: weight 1 / 2N each), at it in bands 1 and 3 (S = 0: weight 0), so the level
    # is the mean power of bands 0 and 2 only (a plain mean of the four would not be)
    n = 40
    frame = run_table(line_truth(n, seed=1), seed=2)
    rng = np.random.default_rng(5)
    on = np.tile([-80 + 10 * np.log10(2), -80.0, -80 + 10 * np.log10(2), -80.0], (n, 1))
    on = on + 0.3 * rng.standard_normal(on.shape)
    names, values = raw_features(_on_run(frame, on, np.full_like(on, -80.0)))
    expect = 10 * np.log10(np.mean(10 ** (on[:, [0, 2]] / 10), axis=1))
    assert values[:, names.index("sleeper_db")] == pytest.approx(expect, abs=0.05)
    assert "passage_db" not in names


def _two_runs(make_run, n=300):
    """Two runs over one line of n sleepers: ``make_run(frame, rng, n)`` adds the feature
    columns to each run's table (its own rng)."""
    truth = line_truth(n, seed=4)
    return [make_run(run_table(truth, seed=s), np.random.default_rng([s, 9]), n)
            for s in (1, 2)]


def _top_row(table):
    """The row at sleeper 150, asserted flagged and the highest score of the line."""
    row = table.loc[table["chainage_m"].sub(150 * 0.6).abs().idxmin()]
    assert row["flagged"] and table["anomaly_score"].idxmax() == row.name
    assert table["flagged"].sum() <= 3
    return row


def test_a_still_sleeper_is_flagged_by_its_level_on_the_sleeper():
    """A missing pad seen only in the sleeper window: 5 dB below the others there."""
    def make(frame, rng, n):
        off = -82.0 + 0.5 * rng.standard_normal((n, len(PASSAGE)))
        on = -78.0 + 0.5 * rng.standard_normal((n, len(PASSAGE)))
        on[150] -= 5.0
        return _on_run(frame, on, off)

    runs = _two_runs(make)
    assert ConditionSettings().scored_mask(("passage_db", "sleeper_db")) == [True, True]
    assert ConditionSettings().scored_mask(("sleeper_db", "quasi_static_m_s")) == [True, True]
    row = _top_row(assess_runs(runs).table)
    assert "LDV level on the sleeper" in row["reason"] and "below neighbours" in row["reason"]


def _quasi_static_run(frame, mean_m_s):
    """A run with the on-sleeper mean velocity (and no band levels)."""
    passage = frame[["sleeper"]].assign(on_mean_velocity_m_s=mean_m_s)
    spectral = frame[["sleeper", "centroid_hz", *BANDS]]
    return run_from_tables(frame.drop(columns=["centroid_hz", *BANDS]), 0.6, spectral, passage)


def test_a_sleeper_that_stops_moving_is_flagged_by_its_quasi_static_velocity():
    """A missing pad: 0.1 mm/s where its neighbours move at 1.2 +- 0.2 mm/s."""
    def make(frame, rng, n):
        mean = 1.2e-3 + 0.2e-3 * rng.standard_normal(n)
        mean[150] = 1e-4
        return _quasi_static_run(frame, mean)

    runs = _two_runs(make)
    names, values = raw_features(runs[0])
    assert values[150, names.index("quasi_static_m_s")] == pytest.approx(1e-4)
    row = _top_row(assess_runs(runs).table)  # the default scores it
    # the difference to the neighbours' median, in mm/s (1.1 less their scatter's draw)
    assert re.search(r"quasi-static velocity on the sleeper 1\.[01]\d mm/s below neighbours",
                     row["reason"])
    assert row["diff_quasi_static_m_s"] == pytest.approx(-1.1e-3, abs=0.2e-3)
