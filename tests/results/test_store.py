"""Per-sleeper results store: files, DuckDB replace-in-one-transaction, the query command."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

import railldv.results.store as store
from railldv.errors import StoreError
from railldv.results import (
    SLEEPER_COLUMNS,
    QualityFlag,
    check_sleeper_table,
    query,
    read_sleepers,
    sleeper_table,
)
from railldv.runs.outputs import save_results


def results(recording_id="rec-A", n=40, level=1e-3, no_result=()):
    sleepers = np.arange(n)
    flags = np.zeros(n, np.int64)
    flags[list(no_result)] = QualityFlag.NO_RESULT | QualityFlag.EDGE
    flags[5] |= QualityFlag.LOW_SNR
    return sleeper_table(
        recording_id, sleepers, time_s=0.5 + 0.1 * sleepers, speed_kmh=18 + 0.1 * sleepers,
        rms_vibration_m_s=level * (1 + 0.01 * sleepers), rms_noise_m_s=np.full(n, 2e-4),
        snr_db=np.full(n, 13.0), dominant_frequency_hz=np.full(n, 120.0), flags=flags,
        n_segments=np.full(n, 9), segment_duration_s=np.full(n, 0.044),
        position_uncertainty_m=np.full(n, 0.004), weight_width_m=np.full(n, 0.0039),
        chainage_m=1000.0 + 0.6 * sleepers)


def save(tmp_path, frame, config="preset = 'ballasted'\n"):
    return save_results(frame, out_dir=tmp_path / "out" / frame["recording_id"].iloc[0],
                        db_path=tmp_path / "results.duckdb", source_path="/data/run.h5",
                        config_toml=config)


def test_files_hold_the_rows_config_and_version(tmp_path):
    frame = results()
    run = save(tmp_path, frame)
    out = tmp_path / "out" / "rec-A"
    back = pd.read_parquet(out / "sleepers.parquet")
    pd.testing.assert_frame_equal(back, frame)
    # '' = no flags; an empty passage_confidence is NaN (no camera-free detection)
    csv = pd.read_csv(out / "sleepers.csv", keep_default_na=False,
                      na_values={"passage_confidence": [""]})
    pd.testing.assert_frame_equal(csv.astype(back.dtypes), back)
    assert list(back.columns) == list(SLEEPER_COLUMNS)
    assert back.loc[5, "flag_names"] == "LOW_SNR"
    meta = json.loads(pq.read_schema(out / "sleepers.parquet").metadata[b"railldv_run"])
    assert meta["config_toml"] == "preset = 'ballasted'\n"
    assert json.loads((out / "run.json").read_text())["railldv_version"] == run.railldv_version
    assert sorted(p.name for p in out.iterdir()) == ["run.json", "sleepers.csv",
                                                     "sleepers.parquet"]


def test_reprocessing_replaces_rows_once(tmp_path):
    db = tmp_path / "results.duckdb"
    save(tmp_path, results("rec-A", level=1e-3))
    save(tmp_path, results("rec-B", n=10))
    save(tmp_path, results("rec-A", n=35, level=3e-3), config="second = true\n")
    counts = query(db, "SELECT recording_id, count(*) AS n, count(DISTINCT sleeper) AS u "
                       "FROM sleepers GROUP BY 1 ORDER BY 1")
    assert counts.to_dict("list") == {"recording_id": ["rec-A", "rec-B"], "n": [35, 10],
                                      "u": [35, 10]}
    a = read_sleepers(db, "rec-A")
    np.testing.assert_allclose(a["rms_vibration_m_s"], 3e-3 * (1 + 0.01 * np.arange(35)))
    recs = query(db, "SELECT * FROM recordings ORDER BY recording_id")
    assert recs["recording_id"].tolist() == ["rec-A", "rec-B"]
    assert recs.loc[0, "config_toml"] == "second = true\n"
    assert recs.loc[0, "status"] == "complete" and recs.loc[0, "completion"] == 1.0


def test_partial_status(tmp_path):
    run = save(tmp_path, results(no_result=[0, 39]))
    assert (run.status, run.n_sleepers, run.n_sleepers_ok) == ("partial", 40, 38)
    row = query(tmp_path / "results.duckdb", "SELECT status, completion FROM recordings")
    assert row.loc[0, "status"] == "partial"
    assert row.loc[0, "completion"] == pytest.approx(38 / 40)


def test_exception_between_delete_and_insert_keeps_previous_rows(tmp_path, monkeypatch):
    db = tmp_path / "results.duckdb"
    save(tmp_path, results(level=1e-3))
    before = read_sleepers(db)
    before_run = query(db, "SELECT * FROM recordings")
    calls = []

    def crash(con, frame, run):
        # The delete has run inside the transaction: the rows are gone in this connection.
        calls.append(con.execute("SELECT count(*) FROM sleepers").fetchone()[0])
        raise RuntimeError("injected crash between delete and insert")

    monkeypatch.setattr(store, "_insert_rows", crash)
    with pytest.raises(RuntimeError, match="injected crash"):
        store.store_results(db, results(level=9e-3), store.run_info(
            results(level=9e-3), source_path="x", config_toml="crash = true\n"))
    assert calls == [0]
    pd.testing.assert_frame_equal(read_sleepers(db), before)
    pd.testing.assert_frame_equal(query(db, "SELECT * FROM recordings"), before_run)
    monkeypatch.undo()
    save(tmp_path, results(level=2e-3))  # the database is still usable
    assert read_sleepers(db)["rms_vibration_m_s"].iloc[0] == pytest.approx(2e-3)


def test_killed_process_mid_write_keeps_previous_rows(tmp_path):
    db = tmp_path / "results.duckdb"
    save(tmp_path, results(level=1e-3))
    before = read_sleepers(db)
    script = textwrap.dedent(f"""
        import os, signal, sys
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        import railldv.results.store as store
        from test_store import results

        def die(con, frame, run):
            con.execute("SELECT count(*) FROM sleepers").fetchone()
            os.kill(os.getpid(), signal.SIGKILL)  # no cleanup, no rollback

        store._insert_rows = die
        frame = results(level=7e-3)
        store.store_results({str(db)!r}, frame,
                            store.run_info(frame, source_path="x", config_toml=""))
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "PYTHONPATH": os.pathsep.join(
                              p for p in (os.environ.get("PYTHONPATH"), "src") if p)})
    assert proc.returncode == -9, proc.stderr
    pd.testing.assert_frame_equal(read_sleepers(db), before)
    assert query(db, "SELECT count(*) AS n FROM recordings")["n"].iloc[0] == 1


def test_bad_tables_are_refused(tmp_path):
    frame = results()
    with pytest.raises(StoreError, match="sleeper numbers repeat"):
        check_sleeper_table(pd.concat([frame, frame.iloc[:1]]))
    with pytest.raises(StoreError, match="exactly one recording_id"):
        check_sleeper_table(pd.concat([frame, results("rec-B")]))
    with pytest.raises(StoreError, match=r"lacks columns \['snr_db'\]"):
        check_sleeper_table(frame.drop(columns="snr_db"))
    with pytest.raises(StoreError, match="different lengths"):
        sleeper_table("r", [0, 1], time_s=[0.0], speed_kmh=[1, 2], rms_vibration_m_s=[1, 2],
                      rms_noise_m_s=[1, 2], snr_db=[1, 2], dominant_frequency_hz=[1, 2],
                      flags=[0, 0], n_segments=[1, 1], segment_duration_s=[1, 1])


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "railldv", *args], capture_output=True,
                          text=True, timeout=120)


def test_query_command_is_read_only(tmp_path):
    save(tmp_path, results())
    db = str(tmp_path / "results.duckdb")
    ok = _cli("query", "SELECT sleeper, speed_kmh, flag_names FROM sleepers WHERE sleeper < 8 "
              "ORDER BY sleeper", "--db", db, "--csv", str(tmp_path / "q.csv"))
    assert ok.returncode == 0, ok.stderr
    assert "8 row(s)" in ok.stdout and "LOW_SNR" in ok.stdout and "18.5" in ok.stdout
    assert pd.read_csv(tmp_path / "q.csv")["sleeper"].tolist() == list(range(8))
    many = _cli("query", "SELECT * FROM sleepers", "--db", db, "--max-rows", "3")
    assert "37 more row(s)" in many.stdout
    write = _cli("query", "DELETE FROM sleepers", "--db", db)
    assert write.returncode == 2
    assert len(write.stderr.strip().splitlines()) == 1 and "read-only" in write.stderr
    assert len(read_sleepers(db)) == 40
    missing = _cli("query", "SELECT 1", "--db", str(tmp_path / "none.duckdb"))
    assert missing.returncode == 2 and "no such results database" in missing.stderr
    bad_sql = _cli("query", "SELEC 1", "--db", db)
    assert bad_sql.returncode == 2 and "query failed" in bad_sql.stderr
