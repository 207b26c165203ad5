"""One folder per exact recording id; an old-layout store is still recognised on rerun."""

from __future__ import annotations

import shutil

import duckdb
import h5py
import pandas as pd
import pytest
from _pipeline_data import SHORT, built

from railldv.parallel import Execution
from railldv.runs.outputs import folder_name, legacy_recording_dir, recording_dir
from railldv.workflows import process_recordings


def copy_with_id(short, folder, recording_id, name):
    path = folder / name
    shutil.copy(short, path)
    with h5py.File(path, "r+") as f:
        f.attrs["recording_id"] = recording_id
    return path


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    return built(SHORT, tmp_path_factory.mktemp("short"))[0]


def run(paths, out, **kw):
    return process_recordings(paths, "ballasted", out_dir=out, figures=False,
                              execution=Execution(workers=1), **kw)


def test_ids_that_sanitise_alike_keep_their_own_files(short, tmp_path):
    a = copy_with_id(short, tmp_path, "a/b", "slash.h5")
    b = copy_with_id(short, tmp_path, "a_b", "underscore.h5")
    out = tmp_path / "out"
    assert [o.status for o in run([a, b], out)] == ["processed", "processed"]
    for rec_id in ("a/b", "a_b"):
        frame = pd.read_parquet(recording_dir(out, rec_id) / "sleepers.parquet")
        assert set(frame["recording_id"]) == {rec_id}
    assert recording_dir(out, "a/b") != recording_dir(out, "a_b")
    assert [o.status for o in run([a, b], out)] == ["skipped", "skipped"]
    folders = duckdb.connect(str(out / "railldv.duckdb"), read_only=True).execute(
        "SELECT recording_id, folder FROM recordings ORDER BY 1").fetchall()
    assert folders == [("a/b", folder_name("a/b")), ("a_b", folder_name("a_b"))]


def test_folder_names_keep_unicode_and_are_unique_per_exact_id():
    name = folder_name('ñ/日本語 "q"')
    assert name.startswith("ñ_日本語_q-") and len(name) == len("ñ_日本語_q-") + 8
    assert folder_name("..").startswith("recording-")
    assert len({folder_name(i) for i in ("..", ".", "recording", "", "a/b", "a_b", "a b",
                                         "A/B")}) == 8
    long = folder_name("x" * 400)
    assert len(long) <= 69 and long != folder_name("x" * 399)
    assert folder_name("con") != "con"  # never a bare reserved name
    for bad in '/\\:*?"<>|\x00\n':
        assert bad not in folder_name(f"a{bad}b")


def test_unicode_and_dot_ids_are_processed_into_their_folders(short, tmp_path):
    ids = ['ñ/日本語 "q"', "..", "x" * 300]
    paths = [copy_with_id(short, tmp_path, rec_id, f"r{i}.h5") for i, rec_id in enumerate(ids)]
    out = tmp_path / "out"
    assert [o.status for o in run(paths, out)] == ["processed"] * 3
    for rec_id in ids:
        assert (recording_dir(out, rec_id) / "sleepers.parquet").is_file()
    assert (out / folder_name(ids[0])).name.startswith("ñ_日本語_q-")
    assert not (tmp_path / "sleepers.parquet").exists()  # ".." never leaves OUT


def test_rerun_of_an_old_layout_store_is_still_skipped(short, tmp_path):
    """A store written before unique folders: no ``folder`` column, ``OUT/<id>/``."""
    out = tmp_path / "out"
    assert [o.status for o in run([short], out)] == ["processed"]
    legacy = legacy_recording_dir(out, SHORT.recording_id)
    recording_dir(out, SHORT.recording_id).rename(legacy)
    with duckdb.connect(str(out / "railldv.duckdb")) as con:
        con.execute("ALTER TABLE recordings DROP COLUMN folder")
    assert [o.status for o in run([short], out)] == ["skipped"]
    with duckdb.connect(str(out / "railldv.duckdb"), read_only=True) as con:
        assert "folder" in {r[0] for r in con.execute("DESCRIBE recordings").fetchall()}
    before = sorted(p.name for p in legacy.iterdir())
    assert [o.status for o in run([short], out, force=True)] == ["processed"]
    assert (recording_dir(out, SHORT.recording_id) / "sleepers.parquet").is_file()
    assert sorted(p.name for p in legacy.iterdir()) == before  # the old folder is left as is
