"""Results schema 2: unit suffixes on the velocity columns; stores of railldv 0.1 (schema 1)
migrate when opened, rows kept (issue 14, item 5).

The old store is a real one: ``tests/data/stores/railldv-0.1.0-schema1.duckdb.gz``, written
by railldv 0.1.0 (see the README beside it).
"""

from __future__ import annotations

import gzip
import shutil
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from test_store import results, save

from railldv.errors import StoreError
from railldv.results import SLEEPER_COLUMNS, ResultsDatabase, query, read_sleepers
from railldv.results.database import stored_version
from railldv.results.schema import COLUMN_RENAMES, RESULTS_SCHEMA_VERSION, renames_since

OLD_STORE = Path(__file__).parents[1] / "data" / "stores" / "railldv-0.1.0-schema1.duckdb.gz"


@pytest.fixture
def old_store(tmp_path):
    path = tmp_path / "railldv.duckdb"
    with gzip.open(OLD_STORE, "rb") as src, open(path, "wb") as dst:
        shutil.copyfileobj(src, dst)
    return path


def _columns(path):
    con = duckdb.connect(str(path), read_only=True)
    try:
        return [r[0] for r in con.execute("DESCRIBE sleepers").fetchall()], stored_version(con)
    finally:
        con.close()


def test_every_velocity_column_names_its_unit():
    assert RESULTS_SCHEMA_VERSION == 2
    assert "rms_vibration_m_s" in SLEEPER_COLUMNS and "rms_noise_m_s" in SLEEPER_COLUMNS
    unitless = {"recording_id", "sleeper", "flags", "flag_names", "n_segments",
                "passage_confidence"}  # a confidence in [0, 1]
    suffixes = ("_s", "_kmh", "_m_s", "_db", "_hz", "_m")
    assert all(c.endswith(suffixes) for c in SLEEPER_COLUMNS if c not in unitless)
    # every renamed column is a current one: the rename table and the columns agree
    assert set(renames_since(1).values()) <= set(SLEEPER_COLUMNS)
    assert COLUMN_RENAMES[2] == {"rms_vibration": "rms_vibration_m_s",
                                 "rms_noise": "rms_noise_m_s"}


def test_the_fixture_is_an_old_store(old_store):
    columns, version = _columns(old_store)
    assert version == 1 and "rms_vibration" in columns and "rms_vibration_m_s" not in columns


def test_a_query_migrates_an_old_store_and_keeps_every_row(old_store):
    rows = read_sleepers(old_store)
    assert list(rows.columns) == list(SLEEPER_COLUMNS)
    assert len(rows) == 10 and sorted(rows["recording_id"].unique()) == ["v1-A", "v1-B"]
    a = rows[rows["recording_id"] == "v1-A"]
    k = np.arange(6)
    expected = 1e-3 * (1 + 0.01 * k)
    expected[5] = np.nan
    np.testing.assert_allclose(a["rms_vibration_m_s"], expected)  # the values, not only names
    np.testing.assert_allclose(a["rms_noise_m_s"], 2e-4)
    np.testing.assert_allclose(a["snr_db"].iloc[:5], 20 * np.log10(expected[:5] / 2e-4))
    assert a["flag_names"].tolist()[2] == "LOW_SNR" and a["flag_names"].tolist()[5] == "NO_RESULT"
    assert _columns(old_store) == (list(SLEEPER_COLUMNS), RESULTS_SCHEMA_VERSION)
    recordings = query(old_store, "SELECT recording_id, n_sleepers FROM recordings "
                                  "ORDER BY recording_id")
    assert recordings.values.tolist() == [["v1-A", 6], ["v1-B", 4]]


def test_writing_into_an_old_store_migrates_it_and_adds_rows(old_store):
    frame = results("rec-new", n=8)
    save_into = old_store.parent
    from railldv.runs.outputs import save_results

    save_results(frame, out_dir=save_into / "out" / "rec-new", db_path=old_store,
                 source_path="/data/new.h5", config_toml="preset = 'ballasted'\n")
    rows = read_sleepers(old_store)
    assert sorted(rows["recording_id"].unique()) == ["rec-new", "v1-A", "v1-B"]
    with ResultsDatabase(old_store) as db:
        assert db.migrated_from is None  # already current: opened twice, migrated once


def test_a_new_store_and_its_files_carry_the_version(tmp_path):
    save(tmp_path, results())
    assert _columns(tmp_path / "results.duckdb")[1] == RESULTS_SCHEMA_VERSION
    meta = pq.read_schema(tmp_path / "out" / "rec-A" / "sleepers.parquet").metadata
    assert meta[b"railldv_results_schema"] == str(RESULTS_SCHEMA_VERSION).encode()
    header = pd.read_csv(tmp_path / "out" / "rec-A" / "sleepers.csv", nrows=0).columns
    assert "rms_vibration_m_s" in header and "rms_vibration" not in header


def test_a_store_of_a_newer_railldv_is_refused(tmp_path):
    save(tmp_path, results())
    db = tmp_path / "results.duckdb"
    con = duckdb.connect(str(db))
    con.execute("UPDATE railldv_schema SET version = 99")
    con.close()
    with pytest.raises(StoreError, match="schema version 99, newer"):
        ResultsDatabase(db)
