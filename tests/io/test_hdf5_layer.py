"""The HDF5 access layer: whole-array writes, reads with named errors, attributes, signals."""

from __future__ import annotations

import hashlib
import json

import h5py
import numpy as np
import pytest

from railldv.errors import InvalidParameterError, RecordingError, StoreError
from railldv.io import Hdf5File, read_attrs, read_signal_dataset, write_datasets
from railldv.runs.batch import recording_fingerprint


def _write(path, **kwargs):
    return write_datasets(path, {"a": np.arange(4.0), "g/b": np.eye(2, dtype=np.int32)},
                          attrs={"format": "test", "n": 3},
                          dataset_attrs={"g/b": {"units": "m/s"}}, **kwargs)


def test_write_datasets_writes_names_attributes_and_the_same_bytes(tmp_path):
    first = _write(tmp_path / "one.h5")
    second = _write(tmp_path / "two.h5")
    assert first.read_bytes() == second.read_bytes()
    with h5py.File(first) as f:
        assert dict(f.attrs) == {"format": "test", "n": 3}
        assert list(f) == ["a", "g"] and f["g/b"].dtype == np.int32
        assert dict(f["g/b"].attrs) == {"units": "m/s"} and not f["a"].attrs
    # the same bytes as writing it by hand in that order
    with h5py.File(tmp_path / "hand.h5", "w") as f:
        f.attrs["format"] = "test"
        f.attrs["n"] = 3
        f.create_dataset("a", data=np.arange(4.0))
        f.create_group("g").create_dataset("b", data=np.eye(2, dtype=np.int32))
        f["g/b"].attrs["units"] = "m/s"
    assert (tmp_path / "hand.h5").read_bytes() == first.read_bytes()


def test_write_datasets_refuses_overwrite_and_stray_attributes(tmp_path):
    path = _write(tmp_path / "x.h5")
    before = path.read_bytes()
    with pytest.raises(StoreError, match=r"x\.h5 exists"):
        _write(path, overwrite=False)
    with pytest.raises(InvalidParameterError, match=r"dataset_attrs name datasets that are "
                       r"not written: \['c'\]"):
        write_datasets(path, {"a": [1.0]}, dataset_attrs={"c": {"units": "s"}})
    assert path.read_bytes() == before
    with pytest.raises(TypeError):  # h5py cannot store it: nothing is left behind
        write_datasets(tmp_path / "bad.h5", {"a": np.array([object()])})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.h5"]


def test_hdf5_file_errors_name_the_file_and_the_field(tmp_path):
    with pytest.raises(RecordingError, match=r"none\.h5: no such file"):
        Hdf5File(tmp_path / "none.h5")
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    with pytest.raises(RecordingError, match=r"junk\.h5: not a readable HDF5 file"):
        Hdf5File(tmp_path / "junk.h5")
    path = _write(tmp_path / "x.h5")
    with Hdf5File(path) as f:
        assert f.dataset_names() == ["a", "g/b"] and "g/b" in f and "g" not in f
        np.testing.assert_array_equal(f.array("g/b"), np.eye(2))
        assert f.attr("n") == 3 and f.attr("units", "g/b") == "m/s"
        with pytest.raises(RecordingError, match=r"x\.h5: no dataset 'c'; the file has: "
                           r"'a', 'g/b'"):
            f.dataset("c")
        with pytest.raises(RecordingError, match=r"x\.h5: missing attribute 'seed'$"):
            f.attr("seed")
        with pytest.raises(RecordingError, match=r"missing attribute 'fs_hz' of 'g/b'"):
            f.attr("fs_hz", "g/b")
        with pytest.raises(RecordingError, match=r"no group or dataset 'h'"):
            f.attrs("h")
    write_datasets(path, {"s": np.array([b"x"]), "one": np.float64(2.0)})
    with Hdf5File(path) as f:
        for name in ("s", "one"):
            with pytest.raises(RecordingError, match=rf"dataset '{name}' is not a numeric"):
                f.array(name)


def test_read_signal_dataset_gives_float64_and_decoded_attributes(tmp_path):
    path = tmp_path / "sig.h5"
    with h5py.File(path, "w") as f:
        ds = f.create_dataset("ldv/velocity", data=np.arange(5, dtype=np.int16))
        ds.attrs["units"] = np.bytes_(b"mm/s")
        ds.attrs["fs_hz"] = 1e4
        f["m"] = np.zeros((2, 2))
    data, attrs = read_signal_dataset(path, "/ldv/velocity")
    assert data.dtype == np.float64 and data.tolist() == [0, 1, 2, 3, 4]
    assert attrs == {"units": "mm/s", "fs_hz": 1e4}
    with pytest.raises(RecordingError, match=r"sig\.h5:m must be a 1-D real array, got shape "
                       r"\(2, 2\)"):
        read_signal_dataset(path, "m")


def test_read_attrs_keeps_the_batch_fingerprint_of_earlier_releases(tmp_path):
    path = tmp_path / "rec.h5"
    with h5py.File(path, "w") as f:
        f.attrs["recording_id"] = np.bytes_(b"line-7")  # fixed-length bytes, as other tools
        f.attrs["history_json"] = json.dumps([{"step": "import"}])
    assert read_attrs(path) == {"recording_id": "line-7",
                                "history_json": '[{"step": "import"}]'}
    size = path.stat().st_size
    expected = hashlib.sha256(json.dumps(["line-7", size, '[{"step": "import"}]'])
                              .encode()).hexdigest()[:32]
    assert recording_fingerprint(path) == expected
    (tmp_path / "junk.h5").write_bytes(b"junk")
    assert recording_fingerprint(tmp_path / "junk.h5") is None
    assert recording_fingerprint(tmp_path / "none.h5") is None


def test_held_open_reads_the_lazy_views_slices_with_one_open(tmp_path, monkeypatch):
    import h5py

    from railldv.io import LazyDataset, held_open

    path = tmp_path / "x.h5"
    data = np.arange(1000.0) ** 1.5
    write_datasets(path, {"ldv/velocity": data})
    lazy = LazyDataset(path, "ldv/velocity", data.shape, data.dtype)
    opens = []
    real_file = h5py.File
    monkeypatch.setattr(h5py, "File", lambda *a, **k: opens.append(a) or real_file(*a, **k))
    with held_open(lazy) as held:
        slices = [held[a:b] for a, b in ((0, 7), (3, 500), (990, 1000), (999, 1200))]
        assert (held.shape, len(held), held.ndim) == (data.shape, 1000, 1)
    assert len(opens) == 1
    for got, (a, b) in zip(slices, ((0, 7), (3, 500), (990, 1000), (999, 1200)), strict=True):
        np.testing.assert_array_equal(got, lazy[a:b])
        np.testing.assert_array_equal(got, data[a:b])
    array = np.ones(5)
    with held_open(array) as same:  # anything but a LazyDataset passes through
        assert same is array


def test_held_open_names_the_file_when_it_is_gone(tmp_path):
    from railldv.io import LazyDataset, held_open

    lazy = LazyDataset(tmp_path / "gone.h5", "ldv/velocity", (10,), np.float64)
    with pytest.raises(RecordingError, match=r"gone\.h5"), held_open(lazy):
        pass
