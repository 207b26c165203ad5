"""Canonical recording format: round trip, lazy chunked reads, and every bad file named."""

from __future__ import annotations

import pickle
import re

import h5py
import numpy as np
import pytest

from railldv.errors import RecordingError, StoreError
from railldv.io import LazyDataset, read_ldv_chunk, read_recording, write_recording
from railldv.recording import FORMAT_NAME, FORMAT_VERSION, SAMPLE_CHUNK_ROWS, Channel


def _same(a, b):
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_round_trip_keeps_every_field(tmp_path, recording):
    path = write_recording(tmp_path / "rec.h5", recording)
    back = read_recording(path, lazy=False)
    assert back.recording_id == "synthetic-A"
    assert back.source == str(path)
    _same(back.ldv_velocity.data, recording.ldv_velocity.data)
    assert back.ldv_velocity.data.dtype == np.float32  # dtype kept, no silent upcast
    assert back.ldv_velocity.fs_hz == recording.ldv_velocity.fs_hz
    assert back.track == recording.track
    for name in ("camera_sleeper_times_s", "camera_reference_times_s", "ldv_reference_times_s"):
        _same(getattr(back, name), getattr(recording, name))
    _same(back.body_acceleration.data, recording.body_acceleration.data)
    _same(back.trackside.acceleration.data, recording.trackside.acceleration.data)
    assert back.trackside.acceleration.t0_s == 0.25
    assert back.trackside.acceleration.fs_hz == recording.ldv_velocity.fs_hz / 2
    _same(back.trackside.sleeper_indices, [4, 5, 6])
    _same(back.encoder.angle.data, recording.encoder.angle.data)
    assert back.encoder.geometry == recording.encoder.geometry
    assert back.metadata == recording.metadata
    assert back.truth_attrs == recording.truth_attrs
    _same(back.truth["ldv_sleeper_times_s"], recording.truth["ldv_sleeper_times_s"])
    assert back.history[-1]["step"] == "write_recording"
    with h5py.File(path) as f:
        assert f.attrs["format"] == FORMAT_NAME and f.attrs["format_version"] == FORMAT_VERSION
        assert f["ldv/velocity"].attrs["units"] == "m/s"
        assert f["ldv/velocity"].chunks == (min(SAMPLE_CHUNK_ROWS, 40000),)
        assert f["ldv/body_acceleration"].chunks[1] == 2


def test_lazy_reads_only_what_is_asked(tmp_path, make_recording):
    rec = make_recording(fs_hz=20000.0, duration_s=10.0, extras=False)
    path = write_recording(tmp_path / "long.h5", rec)
    lazy = read_recording(path)
    data = lazy.ldv_velocity.data
    assert isinstance(data, LazyDataset) and data.shape == (200000,)
    full = np.asarray(rec.ldv_velocity.data)
    _same(lazy.ldv_velocity.read(123_456, 140_000), full[123_456:140_000])
    _same(read_ldv_chunk(path, 70_000, 70_010), full[70_000:70_010])
    blocks = list(lazy.ldv_velocity.iter_chunks(rows=65_536))
    assert [s for s, _ in blocks] == [0, 65_536, 131_072, 196_608]
    _same(np.concatenate([b for _, b in blocks]), full)
    # The view pickles (to worker processes) and reads the same samples there.
    _same(pickle.loads(pickle.dumps(data))[5:9], full[5:9])
    with pytest.raises(RecordingError, match=r"long\.h5.*outside"):
        read_ldv_chunk(path, 199_990, 200_010)
    np.testing.assert_allclose(lazy.ldv_velocity.times_s(10, 12), [10 / 20000, 11 / 20000])


def test_check_samples_finds_nan_written_by_another_tool(tmp_path, recording):
    path = write_recording(tmp_path / "other.h5", recording)
    _corrupt(path, lambda f: f["ldv/body_acceleration"].__setitem__((70_000 % 40_000, 1),
                                                                     np.nan))
    read_recording(path)  # structure is fine; samples are not scanned by default
    with pytest.raises(RecordingError, match=r"other\.h5: .*/ldv/body_acceleration: "
                       r"non-finite sample \(NaN/inf\) at index 30000"):
        read_recording(path, check_samples=True)


def test_write_is_atomic_and_refuses_overwrite(tmp_path, recording):
    dest = tmp_path / "rec.h5"
    write_recording(dest, recording)
    before = dest.read_bytes()
    with pytest.raises(StoreError, match="exists"):
        write_recording(dest, recording, overwrite=False)
    bad = np.asarray(recording.ldv_velocity.data).copy()
    bad[50_00] = np.nan
    recording.ldv_velocity = Channel(bad, recording.ldv_velocity.fs_hz, "m/s")
    with pytest.raises(RecordingError, match=r"/ldv/velocity: non-finite sample .* index 5000"):
        write_recording(dest, recording)
    assert dest.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec.h5"]


def test_invalid_recording_is_not_written(tmp_path, recording):
    recording.camera_reference_times_s = recording.camera_reference_times_s[:1]
    recording.ldv_velocity = Channel(recording.ldv_velocity.data, -5.0, "mm/s")
    with pytest.raises(RecordingError) as info:
        write_recording(tmp_path / "x.h5", recording)
    msg = str(info.value)
    assert "x.h5" in msg
    assert "/camera/reference_times_s: has 1 entries, needs at least 2" in msg
    assert "/ldv/velocity: units 'mm/s' must be 'm/s'" in msg
    assert "/ldv/velocity: sampling rate fs_hz must be finite and > 0" in msg
    assert not (tmp_path / "x.h5").exists()


# --------------------------------------------------------------------------- bad files
def _corrupt(path, edit):
    with h5py.File(path, "r+") as f:
        edit(f)


def _replace(f, name, data, **attrs):
    del f[name]
    ds = f.create_dataset(name, data=data)
    ds.attrs.update(attrs)


BAD_FILES = {
    "missing velocity": (lambda f: f.__delitem__("ldv/velocity"),
                         "/ldv/velocity: dataset is missing"),
    "missing sleepers": (lambda f: f.__delitem__("camera/sleeper_times_s"),
                         "/camera/sleeper_times_s: dataset is missing"),
    "missing track": (lambda f: f.__delitem__("track"), "/track: group is missing"),
    "wrong units": (lambda f: f["ldv/velocity"].attrs.__setitem__("units", "mm/s"),
                    "/ldv/velocity: units attribute is 'mm/s'; must be 'm/s'"),
    "no units": (lambda f: f["ldv/velocity"].attrs.__delitem__("units"),
                 "/ldv/velocity: units attribute is missing; must be 'm/s'"),
    "wrong time units": (lambda f: f["camera/reference_times_s"].attrs.__setitem__(
        "units", "ms"), "/camera/reference_times_s: units attribute is 'ms'; must be 's'"),
    "fs missing": (lambda f: f["ldv/velocity"].attrs.__delitem__("fs_hz"),
                   "/ldv/velocity: attribute 'fs_hz' is missing"),
    "fs zero": (lambda f: f["ldv/velocity"].attrs.__setitem__("fs_hz", 0.0),
                "/ldv/velocity: attribute fs_hz must be finite and > 0, got 0.0"),
    "fs negative": (lambda f: f["encoder/angle_rad"].attrs.__setitem__("fs_hz", -1.0),
                    "/encoder/angle_rad: attribute fs_hz must be finite and > 0"),
    "non-monotonic": (lambda f: _replace(f, "camera/sleeper_times_s",
                                         np.array([1.0, 2.0, 1.5, 3.0]), units="s"),
                      "/camera/sleeper_times_s: times must increase strictly; index 2"),
    "NaN time": (lambda f: _replace(f, "ldv/reference_times_s",
                                    np.array([1.0, np.nan, 3.0, 4.0]), units="s"),
                 "/ldv/reference_times_s: 1 non-finite value(s) (NaN/inf), first at index 1"),
    "one reference": (lambda f: (_replace(f, "ldv/reference_times_s", np.array([1.0]),
                                          units="s"),
                                 _replace(f, "camera/reference_times_s", np.array([0.7]),
                                          units="s")),
                      "/ldv/reference_times_s: has 1 entries, needs at least 2"),
    "unpaired references": (lambda f: _replace(f, "camera/reference_times_s",
                                               np.array([0.5, 1.0, 2.0]), units="s"),
                            "/camera/reference_times_s: 3 reference objects but "
                            "/ldv/reference_times_s has 4"),
    "integer velocity": (lambda f: _replace(f, "ldv/velocity", np.arange(40000),
                                            units="m/s", fs_hz=5000.0),
                         "/ldv/velocity: dtype int64 must be floating point"),
    "integer times": (lambda f: _replace(f, "camera/sleeper_times_s", np.arange(5),
                                         units="s"),
                      "/camera/sleeper_times_s: dtype int64 must be floating point"),
    "2-D velocity": (lambda f: _replace(f, "ldv/velocity", np.zeros((10, 2)), units="m/s",
                                        fs_hz=5000.0),
                     "/ldv/velocity: shape (10, 2) must be (n,)"),
    "width above spacing": (lambda f: f["track"].attrs.__setitem__("sleeper_width_m", 0.7),
                            "/track: sleeper_width_m (0.7) must be smaller"),
    "wrong version": (lambda f: f.attrs.__setitem__("format_version", 2),
                      "/: format_version 2 is not supported"),
    "not ours": (lambda f: f.attrs.__setitem__("format", "something-else"),
                 "this is not a railldv-recording file"),
    "no format": (lambda f: f.attrs.__delitem__("format"), "/: attribute 'format' is missing"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_bad_file_names_file_and_field(tmp_path, recording, case):
    edit, expected = BAD_FILES[case]
    path = write_recording(tmp_path / "field-run.h5", recording)
    _corrupt(path, edit)
    with pytest.raises(RecordingError) as info:
        read_recording(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: "), msg
    assert expected in msg, msg


def test_every_problem_is_reported_at_once(tmp_path, recording):
    path = write_recording(tmp_path / "rec.h5", recording)

    def edit(f):
        f["ldv/velocity"].attrs["units"] = "V"
        del f["ldv/velocity"].attrs["fs_hz"]
        _replace(f, "camera/sleeper_times_s", np.array([3.0, 2.0]), units="s")
        del f["camera/reference_times_s"]

    _corrupt(path, edit)
    with pytest.raises(RecordingError) as info:
        read_recording(path)
    msg = str(info.value)
    for field in ("/ldv/velocity: units", "/ldv/velocity: attribute 'fs_hz'",
                  "/camera/sleeper_times_s: times must increase",
                  "/camera/reference_times_s: dataset is missing"):
        assert field in msg, msg


def test_truncated_file(tmp_path, recording):
    path = write_recording(tmp_path / "cut.h5", recording)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match=re.escape(str(path)) + ".*truncated or corrupt"):
        read_recording(path)
    (tmp_path / "junk.h5").write_bytes(b"not hdf5 at all" * 10)
    with pytest.raises(RecordingError, match=r"junk\.h5: not a readable HDF5 file"):
        read_recording(tmp_path / "junk.h5")
    with pytest.raises(RecordingError, match=r"absent\.h5: no such recording file"):
        read_recording(tmp_path / "absent.h5")


def test_declared_size_without_data_is_rejected(tmp_path, recording):
    """A dataset can declare 10^10 samples in a few kB: it must not pass as a recording."""
    path = write_recording(tmp_path / "forged.h5", recording)

    def forge(f):
        del f["ldv/velocity"]
        ds = f.create_dataset("ldv/velocity", shape=(10**10,), dtype="f4", chunks=(65536,))
        ds[:10] = 0.0
        ds.attrs.update(units="m/s", fs_hz=5000.0)

    _corrupt(path, forge)
    assert path.stat().st_size < 4 * 10**10 / 1000  # the file holds < 0.1 % of the 40 GB
    with pytest.raises(RecordingError, match=r"/ldv/velocity: declares shape \(10000000000,\) "
                       r"but stores only 1 of 152588 chunks \(0 %\); the file is truncated"):
        read_recording(path)

    def forge_contiguous(f):
        del f["ldv/velocity"]
        ds = f.create_dataset("ldv/velocity", shape=(10**6,), dtype="f8")  # never written
        ds.attrs.update(units="m/s", fs_hz=5000.0)

    _corrupt(path, forge_contiguous)
    with pytest.raises(RecordingError, match="its data is not stored"):
        read_recording(path)


def test_references_outside_the_ldv_record(tmp_path, recording):
    recording.ldv_reference_times_s = recording.ldv_reference_times_s + 100.0
    with pytest.raises(RecordingError, match=r"/ldv/reference_times_s: .* must lie within the "
                       "LDV record"):
        write_recording(tmp_path / "x.h5", recording)


def test_contact_force_round_trips_and_is_validated_at_the_boundary(tmp_path, recording):
    ldv = recording.ldv_velocity
    force = np.linspace(5e4, 6e4, ldv.n_samples).astype(np.float32)
    recording.contact_force = Channel(force, ldv.fs_hz, "N", ldv.t0_s)
    back = read_recording(write_recording(tmp_path / "f.h5", recording), lazy=False)
    _same(back.contact_force.data, force)
    assert back.contact_force.units == "N"
    with h5py.File(tmp_path / "f.h5") as f:
        assert f["train/contact_force_n"].attrs["units"] == "N"
    recording.contact_force = Channel(force, ldv.fs_hz, "kN", ldv.t0_s)
    with pytest.raises(RecordingError, match=r"/train/contact_force_n: units 'kN' must be 'N'"):
        write_recording(tmp_path / "g.h5", recording)
    recording.contact_force = Channel(force[:-1], ldv.fs_hz, "N", ldv.t0_s)
    with pytest.raises(RecordingError, match="must share /ldv/velocity's samples"):
        write_recording(tmp_path / "h.h5", recording)
    with h5py.File(tmp_path / "f.h5", "r+") as f:
        f["train/contact_force_n"].attrs["units"] = "lbf"
    with pytest.raises(RecordingError, match="contact_force_n"):
        read_recording(tmp_path / "f.h5")
