"""A declared extent must be backed by stored data, compressed or not (issue 19, item 1).

HDF5 reads a chunk that was never written as zeros; without this check a gzip channel
with 4 of its 9 chunks stored read as a complete recording whose missing sleepers had
an SNR of +25 dB instead of about -19 dB.
"""

from __future__ import annotations

import struct

import h5py
import numpy as np
import pytest

from railldv.errors import RecordingError
from railldv.io import convert_recording, import_recording, read_recording, write_recording
from railldv.io.storage import storage_problem
from railldv.recording import SAMPLE_CHUNK_ROWS

ROWS = SAMPLE_CHUNK_ROWS


def _rewrite(path, name, keep, *, compression="gzip", chunks=(ROWS,)):
    """Replace dataset ``name`` by a copy that stores only the chunks in ``keep``."""
    with h5py.File(path, "r+") as f:
        old = f[name]
        data, attrs = old[()], dict(old.attrs)
        del f[name]
        ds = f.create_dataset(name, shape=data.shape, dtype=data.dtype,
                              chunks=(*chunks, *data.shape[1:]), compression=compression)
        for i in keep:
            ds[i * chunks[0]:(i + 1) * chunks[0]] = data[i * chunks[0]:(i + 1) * chunks[0]]
        ds.attrs.update(attrs)


@pytest.fixture
def nine_chunks(make_recording):
    """A recording whose LDV velocity fills 9 chunks (580 000 samples)."""
    return make_recording(fs_hz=20000.0, duration_s=29.0, extras=True)


@pytest.mark.parametrize("compression", ["gzip", "lzf"])
def test_compressed_channel_missing_chunks_is_rejected(tmp_path, nine_chunks, compression):
    path = write_recording(tmp_path / "cut.h5", nine_chunks, compression=compression)
    _rewrite(path, "ldv/velocity", range(4), compression=compression)
    for lazy in (True, False):
        with pytest.raises(RecordingError, match=r"cut\.h5: .*/ldv/velocity: declares shape "
                           r"\(580000,\) but stores only 4 of 9 chunks \(44 %\); the file is "
                           "truncated or was written incompletely: re-import it"):
            read_recording(path, lazy=lazy)


@pytest.mark.parametrize(("name", "keep", "chunks", "expected"), [
    ("ldv/body_acceleration", [0, 1, 2, 4, 5, 6, 7, 8], (ROWS,),  # 2-D, one gap
     "/ldv/body_acceleration: declares shape (580000, 2) but stores only 8 of 9 chunks"),
    ("camera/sleeper_times_s", [0], (4,),
     "/camera/sleeper_times_s: declares shape ({n},) but stores only 1 of"),
    ("truth/ldv_sleeper_times_s", [1], (8,),
     "/truth/ldv_sleeper_times_s: declares shape ({n},) but stores only 1 of"),
], ids=["body", "sleeper times", "truth"])
def test_every_dataset_is_checked(tmp_path, nine_chunks, name, keep, chunks, expected):
    path = write_recording(tmp_path / "rec.h5", nine_chunks, compression="gzip")
    _rewrite(path, name, keep, chunks=chunks, compression=None)
    with pytest.raises(RecordingError) as info:
        read_recording(path)
    assert expected.format(n=len(nine_chunks.camera_sleeper_times_s)) in str(info.value)


def test_compressed_declaration_without_data_is_rejected(tmp_path, recording):
    path = write_recording(tmp_path / "forged.h5", recording)
    with h5py.File(path, "r+") as f:
        attrs = dict(f["ldv/velocity"].attrs)
        del f["ldv/velocity"]
        ds = f.create_dataset("ldv/velocity", shape=(10**10,), dtype="f4", chunks=(65536,),
                              compression="gzip")
        ds.attrs.update(attrs)
    with pytest.raises(RecordingError, match=r"/ldv/velocity: declares shape \(10000000000,\) "
                       r"but stores only 0 of 152588 chunks \(0 %\)"):
        read_recording(path)


def test_import_with_compression_stores_every_chunk(tmp_path, nine_chunks):
    src = write_recording(tmp_path / "plain.h5", nine_chunks)
    mapping = tmp_path / "map.toml"
    mapping.write_text('format = "hdf5"\n[ldv]\nvelocity = "ldv/velocity"\n'
                       'reference_times = "ldv/reference_times_s"\nunits = "m/s"\n'
                       '[camera]\nsleeper_times = "camera/sleeper_times_s"\n'
                       'reference_times = "camera/reference_times_s"\n'
                       '[track]\nsleeper_spacing_m = 0.6\nsleeper_width_m = 0.22\n')
    for compression in ("gzip", "lzf"):
        out = tmp_path / f"{compression}.h5"
        convert_recording(src, mapping, out, compression=compression)
        with h5py.File(out) as f:
            ds = f["ldv/velocity"]
            assert ds.compression == compression and ds.id.get_num_chunks() == 9
        back = read_recording(out, lazy=False)
        np.testing.assert_array_equal(back.ldv_velocity.data, nine_chunks.ldv_velocity.data)
    # An HDF5 source with a missing chunk is not imported as zeros either.
    _rewrite(src, "ldv/velocity", [0, 1, 2, 3, 5, 6, 7, 8])
    with pytest.raises(RecordingError, match=r"plain\.h5: /ldv/velocity: declares shape "
                       r"\(580000,\) but stores only 8 of 9 chunks \(88 %\)"):
        import_recording(src, mapping)


def _cut_with_eof_patched(path, cut: int):
    """Drop the last ``cut`` bytes and forge the superblock's end-of-file address to match,
    so HDF5 opens the file (superblock version 0: the address is at byte 40)."""
    data = bytearray(path.read_bytes())
    assert data[8] == 0, "superblock version 0 expected"
    data[40:48] = struct.pack("<Q", len(data) - cut)
    path.write_bytes(bytes(data[:len(data) - cut]))


def test_chunks_past_the_end_of_the_file_are_rejected(tmp_path):
    path = tmp_path / "cut.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("pad", data=np.zeros(10))
        f.create_dataset("x", data=np.arange(100_000.0), chunks=(1000,), compression="gzip")
    with h5py.File(path) as f:
        assert storage_problem(f["x"]) is None
    _cut_with_eof_patched(path, 5000)
    with h5py.File(path) as f:  # HDF5 opens it: only the chunk index says what is gone
        assert storage_problem(f["pad"]) is None
        problem = storage_problem(f["x"])
    assert problem is not None
    assert f"/x: its chunks end at byte {path.stat().st_size + 5000} but the file has only " \
           f"{path.stat().st_size} bytes; the file is truncated" in problem


def test_contiguous_data_must_fit_the_file(tmp_path):
    with h5py.File(tmp_path / "c.h5", "w") as f:
        f.create_dataset("x", data=np.arange(1000.0))
        f.create_dataset("never", shape=(100,), dtype="f8")
    with h5py.File(tmp_path / "c.h5") as f:
        ds = f["x"]
        end = ds.id.get_offset() + 8000
        assert storage_problem(ds) is None
        assert storage_problem(ds, file_size=end - 10) == (
            f"/x: its data ends at byte {end} but the file has only {end - 10} bytes (10 "
            "missing); the file is truncated or was written incompletely: re-import it")
        assert storage_problem(f["never"]).startswith("/never: declares shape (100,) (800 bytes) "
                                                 "but its data is not stored (0 bytes, 0 %)")


def test_data_in_other_files_is_rejected(tmp_path):
    layout = h5py.VirtualLayout(shape=(100,), dtype="f8")
    layout[:] = h5py.VirtualSource(str(tmp_path / "absent.h5"), "x", shape=(100,))
    with h5py.File(tmp_path / "vds.h5", "w") as f:
        f.create_virtual_dataset("v", layout, fillvalue=0.0)
    with h5py.File(tmp_path / "vds.h5") as f:
        assert "/v: its data lives in other files" in storage_problem(f["v"])
