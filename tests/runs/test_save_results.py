"""``save_results`` publishes a table's files together with its database rows, or neither
(issue 19, item 7): a failure between the files and the rows, or a kill after the files
are in place but before the COMMIT, leaves the previous pair; the next call settles it."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

import railldv.results.store as store
from railldv.errors import StoreError
from railldv.results import query, read_sleepers
from railldv.runs.outputs import save_results

sys.path.insert(0, str(Path(__file__).parents[1] / "results"))
from test_store import results

SRC = Path(__file__).resolve().parents[2] / "src"


def save(out, db, level, config="preset = 'ballasted'\n"):
    return save_results(results(level=level), out_dir=out / "rec-A", db_path=db,
                        source_path="/data/run.h5", config_toml=config)


def files(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir()}


def pair(out, db):
    """(the folder's files, the database's rows and run) after a call."""
    return files(out / "rec-A"), read_sleepers(db), query(db, "SELECT * FROM recordings")


def assert_same_pair(got, want):
    assert got[0] == want[0]
    pd.testing.assert_frame_equal(got[1], want[1])
    pd.testing.assert_frame_equal(got[2], want[2])


def test_a_failure_between_files_and_rows_leaves_the_previous_pair(tmp_path, monkeypatch):
    out, db = tmp_path / "out", tmp_path / "r.duckdb"
    save(out, db, 1e-3)
    before = pair(out, db)

    def crash(con, frame, run):
        raise RuntimeError("injected failure after the files, before the rows")

    monkeypatch.setattr(store, "_insert_rows", crash)
    with pytest.raises(RuntimeError, match="injected"):
        save(out, db, 9e-3, config="second = true\n")
    assert_same_pair(pair(out, db), before)  # neither the new files nor the new rows
    assert sorted(p.name for p in out.iterdir()) == ["rec-A"]  # no staging left
    monkeypatch.undo()
    run = save(out, db, 9e-3, config="second = true\n")  # a rerun publishes both
    assert json.loads((out / "rec-A" / "run.json").read_text())["processed_utc"] \
        == run.processed_utc
    pd.testing.assert_frame_equal(pd.read_parquet(out / "rec-A" / "sleepers.parquet"),
                                  read_sleepers(db), check_dtype=False)
    assert read_sleepers(db)["rms_vibration_m_s"].iloc[0] == pytest.approx(9e-3)


def test_a_kill_after_the_swap_before_commit_is_undone_by_the_next_call(tmp_path):
    out, db = tmp_path / "out", tmp_path / "r.duckdb"
    save(out, db, 1e-3)
    before = pair(out, db)
    script = textwrap.dedent(f"""
        import os, signal, sys
        from pathlib import Path
        sys.path.insert(0, {str(Path(__file__).parents[1] / "results")!r})
        import railldv.runs.publish as publish
        from railldv.runs.outputs import save_results
        from test_store import results

        swap = publish._swap_in

        def swap_then_die(staging, final):
            swap(staging, final)  # the new files are in place, the rows not committed
            os.kill(os.getpid(), signal.SIGKILL)

        publish._swap_in = swap_then_die
        save_results(results(level=7e-3), out_dir=Path({str(out / "rec-A")!r}),
                     db_path={str(db)!r}, source_path="x", config_toml="killed = true\\n")
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(SRC), os.environ.get("PYTHONPATH")) if p)}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, env=env)
    assert proc.returncode == -9, proc.stderr
    assert (out / ".railldv-old-rec-A").is_dir()  # what the kill left
    assert files(out / "rec-A") != before[0]  # new files beside the old rows, for now
    # The next call (another recording here) first puts the previous folder back.
    save_results(results("rec-B", n=8), out_dir=out / "rec-B", db_path=db,
                 source_path="y", config_toml="")
    assert files(out / "rec-A") == before[0]
    assert not (out / ".railldv-old-rec-A").exists()
    pd.testing.assert_frame_equal(read_sleepers(db, "rec-A"), before[1])


def test_a_folder_with_other_files_is_refused_untouched(tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep me\n")
    with pytest.raises(StoreError, match=r"other files.*notes\.txt"):
        save_results(results(), out_dir=folder, db_path=tmp_path / "r.duckdb",
                     source_path="x", config_toml="")
    assert sorted(p.name for p in folder.iterdir()) == ["notes.txt"]
    assert not (tmp_path / "r.duckdb").exists() or query(
        tmp_path / "r.duckdb", "SELECT count(*) AS n FROM sleepers")["n"].iloc[0] == 0
