"""``railldv import --out``: every destination that cannot be written is one clear line.

Issue 19, items 6 and 7: a folder given as OUT, a folder that cannot be created, OUT under
a file, a read-only destination, a full disk and a name too long ended in tracebacks or
"internal error: OSError"; each is now one ``StoreError`` line (exit 2) naming OUT and
what to change, and nothing (no OUT, no temporary file) is left behind. Tests run as
root, where permissions do not stop writes, so read-only and full disks are simulated
by making the write raise the OS error.
"""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import railldv.io.hdf5 as hdf5
from railldv.cli import main
from railldv.errors import RecordingError, StoreError
from railldv.io import read_recording, write_datasets, write_recording

MAPPING = """[ldv]
velocity = "v"
fs_hz = 1000
reference_times = "lref"
[camera]
sleeper_times = "cam"
reference_times = "cref"
[track]
sleeper_spacing_m = 0.6
sleeper_width_m = 0.22
"""


@pytest.fixture
def source(tmp_path):
    """(csv, mapping) of a minimal recording."""
    cols = {"v": np.zeros(100), "cam": [0.1, 0.2, 0.3], "cref": [0.1, 0.3],
            "lref": [0.01, 0.02]}
    src = tmp_path / "min.csv"
    pd.DataFrame({k: pd.Series(v) for k, v in cols.items()}).to_csv(src, index=False)
    mapping = tmp_path / "map.toml"
    mapping.write_text(MAPPING)
    return src, mapping


def _import(capsys, source, out, *extra) -> str:
    """Run ``railldv import`` in this process; assert exit 2 and return the one line."""
    src, mapping = source
    with pytest.raises(SystemExit) as info:
        main(["import", str(src), "--mapping", str(mapping), "--out", str(out), *extra])
    err = capsys.readouterr().err
    assert info.value.code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return " ".join(err.split())


def _no_temporary_files(folder: Path) -> bool:
    return not [p for p in folder.rglob("*.tmp")]


def test_out_is_a_folder(tmp_path, capsys, source):
    folder = tmp_path / "results"
    (folder / "keep").mkdir(parents=True)
    line = _import(capsys, source, folder, "--force")
    assert line == (f"error: cannot write {folder}: it is a folder; give the path of the file "
                    f"to write, e.g. {folder / 'recording.h5'}")
    assert sorted(p.name for p in folder.iterdir()) == ["keep"]
    assert _no_temporary_files(tmp_path)


@pytest.mark.parametrize("below", ["x.h5", "sub/x.h5"])
def test_out_under_a_file(tmp_path, capsys, source, below):
    (tmp_path / "notes.txt").write_text("a file")
    out = tmp_path / "notes.txt" / below
    line = _import(capsys, source, out)
    assert line == (f"error: cannot write {out}: {tmp_path / 'notes.txt'} is a file, not a "
                    "folder; choose a path whose folders are folders")


def test_out_in_a_folder_that_cannot_be_created(tmp_path, capsys, source, monkeypatch):
    link = tmp_path / "data"
    link.symlink_to(tmp_path / "unmounted" / "disk")
    out = link / "run" / "x.h5"
    line = _import(capsys, source, out)
    assert line == (f"error: cannot write {out}: {link} is a link to "
                    f"{tmp_path / 'unmounted' / 'disk'}, which does not exist; create it or "
                    "choose another folder")

    def no_folder(self, *args, **kwargs):
        raise FileNotFoundError(errno.ENOENT, "No such file or directory", str(self))

    monkeypatch.setattr(Path, "mkdir", no_folder)
    out = tmp_path / "new" / "x.h5"
    line = _import(capsys, source, out)
    assert line == (f"error: cannot write {out}: its folder does not exist and cannot be "
                    "created; choose an existing folder (nothing was written)")


def test_name_too_long(tmp_path, capsys, source):
    for out in (tmp_path / ("a" * 300 + ".h5"), tmp_path / ("b" * 300) / "x.h5"):
        line = _import(capsys, source, out)
        assert line == (f"error: cannot write {out}: the file name or path is too long; "
                        "choose a shorter name or folder (nothing was written)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.toml", "min.csv"]


def _failing(code: int | None, text: str):
    def fail(*args, **kwargs):
        raise OSError(code, text) if code is not None else OSError(text)
    return fail


WRITE_FAILURES = {
    "read-only": (errno.EROFS, "Read-only file system",
                  "the destination is on a read-only file system; write to a writable folder"),
    "disk full": (errno.ENOSPC, "No space left on device",
                  "no space left on the device; free some space or write to another disk"),
    "name too long": (errno.ENAMETOOLONG, "File name too long",
                      "the file name or path is too long; choose a shorter name or folder"),
    # h5py's own failures carry the errno in the HDF5 message only
    "disk full in HDF5": (None, "Unable to synchronously write data (file write failed: "
                          "time = x, filename = 'y', errno = 28, error message = 'No space "
                          "left on device')",
                          "no space left on the device; free some space or write to another "
                          "disk"),
}


@pytest.mark.parametrize("where", ["_write_root", "_write_channel"])
@pytest.mark.parametrize("case", list(WRITE_FAILURES))
def test_write_failures_are_one_clear_line(tmp_path, capsys, source, monkeypatch, case,
                                           where):
    code, text, why = WRITE_FAILURES[case]
    monkeypatch.setattr(hdf5, where, _failing(code, text))
    out = tmp_path / "out" / "rec.h5"
    line = _import(capsys, source, out)
    assert line == f"error: cannot write {out}: {why} (nothing was written)"
    assert not out.exists() and _no_temporary_files(tmp_path)


def test_read_only_folder_when_creating_the_temporary_file(tmp_path, capsys, source,
                                                           monkeypatch):
    monkeypatch.setattr(tempfile, "mkstemp", _failing(errno.EROFS, "Read-only file system"))
    line = _import(capsys, source, tmp_path / "rec.h5")
    assert "the destination is on a read-only file system; write to a writable folder" in line


def test_the_api_raises_store_error_too(tmp_path, recording, monkeypatch):
    with pytest.raises(StoreError, match=r"cannot write .*: it is a folder"):
        write_recording(tmp_path, recording)
    with pytest.raises(StoreError, match=r"cannot write .*: it is a folder"):
        write_datasets(tmp_path, {"x": np.zeros(3)})
    monkeypatch.setattr(hdf5, "_write_channel", _failing(errno.ENOSPC, "No space"))
    with pytest.raises(StoreError, match="no space left on the device"):
        write_recording(tmp_path / "r.h5", recording)
    assert os.listdir(tmp_path) == []


def test_a_failing_source_read_is_not_blamed_on_the_destination(tmp_path, recording,
                                                                monkeypatch):
    """An OSError reading the source names the channel and the source, not OUT."""
    path = write_recording(tmp_path / "src.h5", recording)
    lazy = read_recording(path)
    monkeypatch.setattr(type(lazy.ldv_velocity.data), "__getitem__",
                        _failing(errno.EIO, "Input/output error"))
    with pytest.raises(RecordingError, match=r"/ldv/velocity: cannot read the source "
                       r"samples from index 0 \(\[Errno 5\] Input/output error\); check the "
                       "source file"):
        write_recording(tmp_path / "copy.h5", lazy)
    assert not (tmp_path / "copy.h5").exists()
