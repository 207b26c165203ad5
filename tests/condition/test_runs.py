"""Runs of one line matched by chainage; missing sleepers and other lines never crash."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from railldv.condition import assess_runs

sys.path.insert(0, str(Path(__file__).parent))
from _runs import line_truth, run_results, run_table


def test_runs_are_matched_by_chainage_and_missing_sleepers_are_counted():
    truth = line_truth(120, seed=8)
    truth["level_db"][60] += 8
    full = run_table(truth, seed=1)
    part = run_table(truth, seed=2)
    part = part[(part["sleeper"] < 30) | (part["sleeper"] >= 50)]  # a gap in run 2
    table = assess_runs([run_results(full), run_results(part)]).table
    assert len(table) == 120
    gap = (table["chainage_m"] >= 30 * 0.6 - 1e-9) & (table["chainage_m"] < 50 * 0.6 - 1e-9)
    assert (table.loc[gap, "n_recordings"] == 1).all()
    assert (table.loc[~gap, "n_recordings"] == 2).all()
    assert table["anomaly_score"].idxmax() == 60


def test_a_recording_of_another_line_is_left_out_with_a_note():
    truth = line_truth(80, seed=9)
    other = run_table(line_truth(50, seed=10), seed=3, recording_id="elsewhere")
    result = assess_runs([run_results(run_table(truth, seed=1)),
                          run_results(other, spacing_m=0.65)])
    assert result.recording_ids == ("run1",)
    assert any("elsewhere" in note and "another line" in note for note in result.notes)


def test_a_run_with_no_usable_sleeper_and_unusable_rows_do_not_crash():
    truth = line_truth(60, seed=11)
    good = run_table(truth, seed=1)
    bad = run_table(truth, seed=2, recording_id="bad")
    bad["flags"] = 32  # NO_RESULT everywhere
    bad["rms_vibration_m_s"] = np.nan
    result = assess_runs([run_results(good), run_results(bad)])
    assert len(result.table) == 60
    assert any("bad" in note for note in result.notes)


def test_a_chainage_column_is_used_when_the_results_have_one():
    """Results with chainage_m (field recordings): runs starting at different sleepers
    line up by chainage, not by sleeper number."""
    truth = line_truth(100, seed=14)
    truth["level_db"][70] += 9
    first = run_table(truth, seed=1)
    first["chainage_m"] = 1000.0 + 0.6 * first["sleeper"]
    second = run_table(truth, seed=2).iloc[20:].reset_index(drop=True)  # camera started late
    second["chainage_m"] = 1000.0 + 0.6 * (second["sleeper"])
    second["sleeper"] = np.arange(len(second))  # its own numbering from 0
    result = assess_runs([run_results(first), run_results(second)])
    table = result.table
    assert result.chainage_source == "chainage_m"
    assert not any("sleeper number" in note for note in result.notes)
    assert table["chainage_m"].min() == 1000.0 and len(table) == 100
    top = table.loc[table["anomaly_score"].idxmax()]
    assert top["chainage_m"] == 1000.0 + 0.6 * 70 and top["n_recordings"] == 2
