"""Never a wrong or lost result without an error: bad --db/--out, full or read-only disks,
a locked database, a failure between the rows and the files, leftovers of a killed run."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import subprocess
import sys
import warnings

import pandas as pd
import pytest
from _pipeline_data import SHORT, built

import railldv.results.database as database
from railldv.errors import StoreError
from railldv.parallel import Execution
from railldv.results import read_sleepers
from railldv.runs import batch, publish
from railldv.runs.outputs import recording_dir
from railldv.workflows import process_recordings


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    return built(SHORT, tmp_path_factory.mktemp("short"))[0]


def run(paths, out, **kw):
    return process_recordings(paths, "ballasted", out_dir=out, figures=False,
                              execution=Execution(workers=1), **kw)


def snapshot(folder):
    """The folder's result files (block checkpoints of an unfinished run aside)."""
    return {p.relative_to(folder): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and ".blocks" not in p.parts}


def no_work(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("computing started")

    monkeypatch.setattr(batch, "prepare_recording", refuse)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "railldv", *args], capture_output=True,
                          text=True, timeout=300)


def test_cli_db_that_is_not_a_duckdb_file_is_refused_first(short, tmp_path):
    notdb = tmp_path / "notdb.csv"
    notdb.write_text("a,b\n1,2\n")
    proc = _cli("process", str(short), "--out", str(tmp_path / "out"), "--db", str(notdb))
    assert proc.returncode == 2, proc.stdout
    assert len(proc.stderr.strip().splitlines()) == 1 and "not a DuckDB" in proc.stderr
    assert "done" not in proc.stdout
    assert notdb.read_text() == "a,b\n1,2\n"
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kind", ["memory", "folder", "out is a file"])
def test_bad_db_or_out_is_refused_before_any_work(short, tmp_path, monkeypatch, kind):
    no_work(monkeypatch)
    out, db = tmp_path / "out", None
    if kind == "memory":
        db = ":memory:"
    elif kind == "folder":
        db = tmp_path
    else:
        out.write_text("my notes\n")
    with pytest.raises(StoreError, match=r"--db|--out") as info:
        run([short], out, db_path=db)
    assert "\n" not in str(info.value)
    if kind == "out is a file":
        assert out.read_text() == "my notes\n"


@pytest.mark.parametrize(("code", "hint"), [(errno.EROFS, "writable folder"),
                                            (errno.ENOSPC, "free some space"),
                                            (errno.ENAMETOOLONG, "shorter")])
@pytest.mark.parametrize("where", ["file", "folder"])
def test_os_errors_are_one_line_saying_how_to_fix(short, tmp_path, monkeypatch, code, hint,
                                                  where):
    def fail(*args, **kwargs):
        raise OSError(code, os.strerror(code), str(tmp_path / "out" / "x"))

    import railldv.fileio as fileio

    if where == "file":
        monkeypatch.setattr(fileio.tempfile, "mkstemp", fail)
    else:
        # every writer stages through publish.staged (the batch streams its rows)
        monkeypatch.setattr(publish, "staging_dir", fail)
    [outcome] = run([short], tmp_path / "out")
    assert outcome.status == "failed"
    assert outcome.message.startswith(str(short))
    assert hint in outcome.message  # the fix, in words (fileio.describe_os_error)
    assert "internal error" not in outcome.message and "\n" not in outcome.message


def test_warnings_go_to_processing_json_not_the_terminal(short, tmp_path):
    def noisy(result, folder):
        warnings.warn("invalid value encountered in divide", RuntimeWarning, stacklevel=1)
        warnings.warn("Glyph 26085 missing from font(s) DejaVu Sans.", UserWarning,
                      stacklevel=1)
        return {}

    with warnings.catch_warnings(record=True) as escaped:
        warnings.simplefilter("always")
        [outcome] = batch.process_recordings([short], "ballasted", out_dir=tmp_path,
                                             extras=noisy)
    assert outcome.status == "processed"
    assert not [w for w in escaped if "Glyph" in str(w.message) or "divide" in str(w.message)]
    meta = json.loads((outcome.outputs["folder"] / "processing.json").read_text())
    text = "\n".join(meta["warnings"])
    assert "RuntimeWarning: invalid value encountered in divide" in text
    assert "UserWarning: Glyph 26085 missing" in text


def test_a_locked_database_fails_before_any_work(short, tmp_path, monkeypatch):
    out = tmp_path / "out"
    assert [o.status for o in run([short], out)] == ["processed"]
    folder = recording_dir(out, SHORT.recording_id)
    before = snapshot(folder)
    db = out / "railldv.duckdb"
    holder = subprocess.Popen(  # a read-only `railldv query` still holds a lock
        [sys.executable, "-c", "import duckdb, sys; con = duckdb.connect(sys.argv[1], "
         "read_only=True); print('ready', flush=True); sys.stdin.read()", str(db)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ready"
        monkeypatch.setattr(database, "LOCK_TIMEOUT_S", 0.0)
        no_work(monkeypatch)
        with pytest.raises(StoreError, match=f"in use by .*PID {holder.pid}") as info:
            run([short], out, force=True)
        assert "\n" not in str(info.value)
    finally:
        holder.communicate("", timeout=60)
    assert snapshot(folder) == before


def _two_runs(short, out, monkeypatch, fail):
    assert [o.status for o in run([short], out)] == ["processed"]
    folder = recording_dir(out, SHORT.recording_id)
    before, rows = snapshot(folder), read_sleepers(out / "railldv.duckdb")
    fail(monkeypatch)
    [outcome] = run([short], out, options={"weighting": "centre"})
    monkeypatch.undo()
    return folder, before, rows, outcome


def _insert_fails(monkeypatch):
    import railldv.results.store as store

    def fail(*args):
        raise StoreError("injected: the rows could not be inserted")

    monkeypatch.setattr(store, "_insert_rows", fail)  # rows from a frame (in memory)
    monkeypatch.setattr(store, "_insert_table", fail)  # rows from the staged table (stream)


def _swap_then_fail(monkeypatch):
    original = publish._swap_in

    def fail(staging, final):
        original(staging, final)
        raise RuntimeError("injected between the folder swap and COMMIT")

    monkeypatch.setattr(publish, "_swap_in", fail)


@pytest.mark.parametrize("fail", [_insert_fails, _swap_then_fail])
def test_a_failure_between_rows_and_files_keeps_the_old_pair(short, tmp_path, monkeypatch,
                                                             fail):
    out = tmp_path / "out"
    folder, before, rows, outcome = _two_runs(short, out, monkeypatch, fail)
    assert outcome.status == "failed" and "injected" in outcome.message
    assert snapshot(folder) == before
    pd.testing.assert_frame_equal(read_sleepers(out / "railldv.duckdb"), rows)
    assert sorted(p.name for p in out.iterdir()) == sorted(["railldv.duckdb", folder.name])
    assert [o.status for o in run([short], out)] == ["skipped"]  # still the finished run


def test_a_kill_between_swap_and_commit_is_undone_on_the_next_run(short, tmp_path,
                                                                   monkeypatch):
    def killed(monkeypatch):
        _swap_then_fail(monkeypatch)
        monkeypatch.setattr(publish, "_swap_back", lambda final: None)  # no cleanup: killed

    out = tmp_path / "out"
    folder, before, rows, _ = _two_runs(short, out, monkeypatch, killed)
    assert (out / f"{publish.BACKUP_PREFIX}{folder.name}").is_dir()  # the state a kill leaves
    assert snapshot(folder) != before
    assert [o.status for o in run([short], out)] == ["skipped"]  # old folder put back
    assert snapshot(folder) == before
    pd.testing.assert_frame_equal(read_sleepers(out / "railldv.duckdb"), rows)
    assert not list(out.glob(".railldv-*"))


def test_a_kill_after_commit_keeps_the_new_pair(short, tmp_path):
    out = tmp_path / "out"
    assert [o.status for o in run([short], out)] == ["processed"]
    folder = recording_dir(out, SHORT.recording_id)
    before = snapshot(folder)
    stale = out / f"{publish.BACKUP_PREFIX}{folder.name}"
    stale.mkdir()
    (stale / "run.json").write_text("{}")
    (out / f"{publish.STAGING_PREFIX}other").mkdir()
    assert [o.status for o in run([short], out)] == ["skipped"]
    assert snapshot(folder) == before and not list(out.glob(".railldv-*"))


def test_temporaries_of_a_killed_run_are_removed_on_the_next(short, tmp_path):
    out = tmp_path / "out"
    assert [o.status for o in run([short], out)] == ["processed"]
    folder = recording_dir(out, SHORT.recording_id)
    ours = [folder / ".sleepers.parquet.k2j_4x9a.tmp", out / ".railldv.duckdb.abcdefgh.tmp"]
    theirs = [folder / "notes.tmp", out / ".hidden.tmp", folder / "x.abcdefgh.tmp"]
    for path in ours + theirs:
        path.write_bytes(b"\0" * 1000)
        os.utime(path, (1e9, 1e9))
    assert [o.status for o in run([short], out)] == ["skipped"]
    assert not [p for p in ours if p.exists()]
    assert all(p.exists() for p in theirs)


def test_warnings_of_the_blocks_go_to_processing_json(short, tmp_path, monkeypatch):
    from railldv.runs import checkpoint

    original = checkpoint.process_block

    def noisy_block(block):
        warnings.warn("overflow encountered in multiply", RuntimeWarning, stacklevel=1)
        return original(block)

    monkeypatch.setattr(checkpoint, "process_block", noisy_block)
    with warnings.catch_warnings(record=True) as escaped:
        warnings.simplefilter("always")
        [outcome] = run([short], tmp_path / "out", options={"block_sleepers": 4})
    assert outcome.status == "processed"
    assert not [w for w in escaped if "overflow" in str(w.message)]
    meta = json.loads((outcome.outputs["folder"] / "processing.json").read_text())
    [line] = [w for w in meta["warnings"] if "overflow" in w]
    assert line.startswith("RuntimeWarning: overflow encountered in multiply")
    assert line.endswith("[x3]")  # 12 sleepers in blocks of 4, one line with its count
