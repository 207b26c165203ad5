"""Two runs of one line joined by chainage (opposite directions, partial overlap)."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.errors import StoreError
from railldv.results import join_by_chainage, join_runs, sleeper_table
from railldv.runs.outputs import save_results

SPACING_M = 0.6


def _line_snr(chainage_m):
    """A property of each physical sleeper, the same whichever run measures it."""
    return 10.0 + 5.0 * np.sin(np.asarray(chainage_m) / 3.0)


def _run(recording_id, chainage_m, true_chainage_m=None, time_offset_s=0.0):
    n = len(chainage_m)
    true_chainage_m = chainage_m if true_chainage_m is None else true_chainage_m
    sleepers = np.arange(n)
    return sleeper_table(
        recording_id, sleepers, time_s=time_offset_s + 0.1 * sleepers,
        speed_kmh=np.full(n, 20.0), rms_vibration_m_s=np.full(n, 1e-3),
        rms_noise_m_s=np.full(n, 1e-4), snr_db=_line_snr(true_chainage_m),
        dominant_frequency_hz=np.full(n, 150.0), flags=np.zeros(n, np.int64),
        n_segments=np.ones(n), segment_duration_s=np.full(n, 0.04),
        position_uncertainty_m=0.003, weight_width_m=0.003, chainage_m=chainage_m)


@pytest.fixture
def two_runs():
    # Run A goes up the line from km 1.000 (sleepers to km 1.0234); run B comes down over
    # the same sleepers from km 1.0264 to km 1.0114, its chainage read with 2 cm of error.
    a = _run("up", 1000.0 + SPACING_M * np.arange(40))
    b_true = 1026.4 - SPACING_M * np.arange(26)
    b = _run("down", b_true + 0.02 * np.sin(np.arange(26)), b_true, time_offset_s=100.0)
    return a, b, b_true


def test_join_pairs_the_same_physical_sleepers(two_runs):
    a, b, b_true = two_runs
    joined = join_by_chainage(a, b)
    # Overlap: km 1.0114 to 1.0234, i.e. A sleepers 19..39 (21 pairs).
    assert list(joined["sleeper_1"]) == list(range(19, 39 + 1))
    np.testing.assert_allclose(joined["chainage_m"], 1000.0 + SPACING_M * np.arange(19, 40))
    # B numbers from its own start (sleeper k of B is at 1026.4 - 0.6 k) ...
    np.testing.assert_array_equal(joined["sleeper_2"],
                                  np.rint((1026.4 - joined["chainage_m"]) / SPACING_M))
    # ... and the property of each physical sleeper agrees across the two runs.
    np.testing.assert_allclose(joined["snr_db_1"], _line_snr(joined["chainage_m"]))
    np.testing.assert_allclose(joined["snr_db_2"], _line_snr(
        b_true[joined["sleeper_2"].to_numpy(int)]))
    assert np.max(np.abs(joined["chainage_difference_m"])) < 0.03
    assert joined["recording_id_1"].eq("up").all() and joined["recording_id_2"].eq("down").all()


def test_a_tight_tolerance_keeps_only_close_pairs(two_runs):
    a, b, _ = two_runs
    joined = join_by_chainage(a, b, tolerance_m=0.01)
    assert 0 < len(joined) < 21
    assert np.all(np.abs(joined["chainage_difference_m"]) <= 0.01)


def test_join_from_the_results_database(tmp_path, two_runs):
    a, b, _ = two_runs
    db = tmp_path / "line.duckdb"
    for frame in (a, b):
        save_results(frame, out_dir=tmp_path / frame["recording_id"].iloc[0], db_path=db,
                     source_path="/data/run.h5", config_toml="")
    joined = join_runs(db, "up", "down")
    assert list(joined["sleeper_1"]) == list(range(19, 40))
    with pytest.raises(StoreError, match=r"no results for recording 'other'"):
        join_runs(db, "up", "other")


def test_runs_without_chainage_say_how_to_get_it(two_runs):
    a, _, _ = two_runs
    blind = a.assign(chainage_m=np.nan)
    with pytest.raises(StoreError, match=r"no sleeper has a chainage; give the recording "
                                         r"/camera/sleeper_chainage_m"):
        join_by_chainage(a, blind)
