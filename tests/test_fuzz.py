"""Hostile input at every public entry point ends in a railldv.errors error (or a result).

Property-based (hypothesis, bounded examples) and table-driven: any outcome but
a :class:`RailLdvError` or a well-formed result is a bug, and no failed input may
leave a result that looks complete.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import railldv
from railldv.errors import RailLdvError, RecordingError, StoreError

FUZZ = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])
FS = 100e3
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)
JUNK = st.one_of(st.none(), st.booleans(), st.text(max_size=5), st.lists(st.integers(),
                                                                         max_size=2))


def _ok_or_railldv_error(fn):
    try:
        return fn()
    except RailLdvError as exc:
        assert str(exc).strip(), "an error without a message"
        return exc


# ------------------------------------------------------------------ separation
def _separation_invariants(x, out, fs):
    sys.path.insert(0, str(Path(__file__).parent / "separation"))
    from _invariants import assert_separation_invariants

    from railldv.config import SeparationParams

    assert_separation_invariants(x, out, fs, SeparationParams())


# up to 1e300, where x0 = x1 + xi1 holds exactly; beyond, a step between +-DBL_MAX
# saturates at the largest float (tests/separation/test_method.py proves that case)
SIGNAL_FLOAT = st.one_of(st.floats(-1e300, 1e300, width=64), st.sampled_from([
    math.nan, math.inf, -math.inf]))


@FUZZ
@given(arrays(np.float64, st.integers(0, 600), elements=SIGNAL_FLOAT))
def test_separate_any_float_signal(x):
    from railldv.errors import InputSignalError
    from railldv.separation import minimum_length

    out = _ok_or_railldv_error(lambda: railldv.separate(x, FS))
    valid = not np.isinf(x).any() and np.isfinite(x).sum() >= minimum_length()
    if valid:  # x0 = x1 + xi1, xi = xi1 + xi2, Step 3 = SciPy on x1, labels, ...
        assert not isinstance(out, RailLdvError), out
        _separation_invariants(x, out, FS)
    else:  # too few finite samples, or +-inf: refused, never a result
        assert isinstance(out, InputSignalError)


@pytest.mark.parametrize(("x", "expected"), [
    (np.full(2000, 1e300), 1e300), (np.full(2000, 5e-324), 5e-324), (np.ones(2000), 1.0),
    (np.zeros(2000), 0.0), (np.full(2000, np.nan), None),
    (np.r_[np.zeros(999), np.inf, np.zeros(1000)], None), (np.zeros(0), None),
    (np.zeros(1), None), (np.zeros((0, 300)), None), (np.zeros((2, 2, 300)), None),
    ("abc", None), (None, None), (np.zeros(300, complex), None),
    ([np.zeros(300), np.zeros(0)], None), ([[1.0], [2.0, 3.0]], None), ([1.0, [2.0]], None),
    ([[[1.0], [2.0, 3.0]]], None)], ids=lambda v: re.sub(r"[^\w.+-]+", "_", repr(v))[:48])
def test_separate_edge_signals(x, expected):
    """Constants are valid (vibration = the constant, noise 0); the rest is refused."""
    from railldv.errors import InputSignalError

    _ok_or_railldv_error(lambda: railldv.separate_batch(x, FS))  # a result or a railldv error
    out = _ok_or_railldv_error(lambda: railldv.separate(x, FS))
    if expected is None:
        assert isinstance(out, InputSignalError)
        return
    assert not isinstance(out, RailLdvError), out
    _separation_invariants(x, out, FS)
    np.testing.assert_allclose(out.vibration, expected, rtol=1e-12, atol=0)
    assert np.max(np.abs(out.noise)) <= 1e-12 * expected


@FUZZ
@given(st.one_of(ANY_FLOAT, JUNK))
def test_separate_any_sampling_rate(fs):
    """A result exactly for a real fs with f_H = 2 kHz < fs / 2 and f_H >= 1e-7 fs."""
    from railldv.errors import InvalidParameterError

    x = np.random.default_rng(0).standard_normal(400)
    out = _ok_or_railldv_error(lambda: railldv.separate(x, fs))
    number = isinstance(fs, (int, float)) and not isinstance(fs, bool)
    if number and math.isfinite(fs) and 4000.0 < fs <= 2e10:
        assert not isinstance(out, RailLdvError), out
        assert out.fs_hz == fs
        _separation_invariants(x, out, fs)
    else:
        assert isinstance(out, InvalidParameterError)


# ------------------------------------------------------------------ simulators
@FUZZ
@given(st.one_of(ANY_FLOAT, JUNK, st.integers(-10, 10**12)),
       st.one_of(st.floats(max_value=0.005), st.just(math.nan), st.just(math.inf),
                 st.just(1e9), JUNK),
       st.one_of(st.integers(-5, 2**70), ANY_FLOAT, JUNK))
def test_simulate_speckle_any_arguments(speed, duration, seed):
    cfg = railldv.load_config("ballasted")
    out = _ok_or_railldv_error(lambda: railldv.simulate_speckle(cfg, speed, duration,
                                                                seed=seed))
    if not isinstance(out, RailLdvError):
        assert np.isfinite(out).all()


@pytest.mark.parametrize("kwargs", [
    {"speed_kmh": 0}, {"speed_kmh": -3}, {"speed_kmh": math.nan}, {"speed_kmh": math.inf},
    {"speed_kmh": "fast"}, {"speed_kmh": None}, {"speed_kmh": True}, {"speed_kmh": 1e9},
    {"speed_kmh": 10.0, "seed": -1}, {"speed_kmh": 10.0, "seed": 1.5},
    {"speed_kmh": 10.0, "seed": "x"}, {"speed_kmh": 10.0, "sleepers": [10**9]},
    {"speed_kmh": 10.0, "method": "nope"}], ids=repr)
def test_simulate_track_bad_arguments(kwargs):
    with pytest.raises(RailLdvError):
        railldv.simulate_track("vtrack", **kwargs)


# ---------------------------------------------------------------------- configs
@FUZZ
@given(st.text(max_size=200))
def test_load_config_random_toml(tmp_path, text):
    path = tmp_path / "random.toml"
    path.write_text(text, encoding="utf-8")
    out = _ok_or_railldv_error(lambda: railldv.load_config(str(path)))
    if not isinstance(out, RailLdvError):  # a config that loads survives its own TOML
        again = tmp_path / "again.toml"
        again.write_text(out.to_toml(), encoding="utf-8")
        assert railldv.load_config(str(again)) == out


_KEYS = ["separation.f_low_hz", "separation.f_high_hz", "separation.ar_order",
         "speckle.wavelength_m", "track.support_scatter", "separation.nonsense", "nope",
         "separation", "track.sleeper_spacing_m"]


@FUZZ
@given(st.sampled_from(_KEYS), st.one_of(ANY_FLOAT, JUNK, st.integers(-10**20, 10**20),
                                         st.just("80 Hz"), st.just("1e3")))
def test_config_overrides_wrong_types_units_ranges(key, value):
    out = _ok_or_railldv_error(lambda: railldv.load_config("ballasted", {key: value}))
    if isinstance(out, RailLdvError):
        return
    # accepted: the key is a real field, now holding the value (numbers compared as floats)
    section, _, name = key.partition(".")
    assert name, f"{key!r} accepted without a field"
    got = getattr(getattr(out, section), name)
    assert isinstance(got, (int, float)) and not math.isnan(got)
    assert float(got) == float(value)
    assert type(out).model_validate(out.model_dump()) == out  # still a valid configuration


@pytest.mark.parametrize("key", ["separation.f_high_hz", "track.sleeper_spacing_m",
                                 "vehicle.mass_kg", "ldv.sampling_rate_hz"])
@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_config_refuses_a_non_finite_value(key, value):
    with pytest.raises(RailLdvError, match=key.split(".")[1]):
        railldv.load_config("ballasted", {key: value})


# ------------------------------------------------------------------- recordings
@pytest.fixture(scope="module")
def good_file(tmp_path_factory):
    sys.path.insert(0, str(Path(__file__).parent / "io"))
    from _pipeline_data import SHORT, built

    return built(SHORT, tmp_path_factory.mktemp("fuzz"))[0]


def _broken_copy(good, folder: Path, name: str, edit) -> Path:
    path = folder / f"{name}.h5"
    path.write_bytes(Path(good).read_bytes())
    with h5py.File(path, "r+") as f:
        edit(f)
    return path


def _replace(f, name, data, attrs=None, **kw):
    old = dict(f[name].attrs)
    del f[name]
    ds = f.create_dataset(name, data=data, **kw) if data is not None else f.create_dataset(
        name, **kw)
    for k, v in (old if attrs is None else attrs).items():
        ds.attrs[k] = v


EDITS = {
    "int_ldv": lambda f: _replace(f, "ldv/velocity", np.zeros(1000, np.int32)),
    "string_ldv": lambda f: _replace(f, "ldv/velocity", np.array([b"a"] * 10)),
    "no_fs": lambda f: f["ldv/velocity"].attrs.__delitem__("fs_hz"),
    "fs_text": lambda f: f["ldv/velocity"].attrs.__setitem__("fs_hz", "fast"),
    "fs_zero": lambda f: f["ldv/velocity"].attrs.__setitem__("fs_hz", 0.0),
    "no_units": lambda f: f["ldv/velocity"].attrs.__delitem__("units"),
    "no_format": lambda f: f.attrs.__delitem__("format"),
    "no_spacing": lambda f: f["track"].attrs.__delitem__("sleeper_spacing_m"),
    "nan_times": lambda f: f["camera/sleeper_times_s"].__setitem__(3, np.nan),
    "int_times": lambda f: _replace(f, "camera/sleeper_times_s", np.arange(12)),
    "backwards_times": lambda f: _replace(f, "camera/sleeper_times_s",
                                          f["camera/sleeper_times_s"][()][::-1].copy()),
    "claims_1e12": lambda f: _replace(f, "ldv/velocity", None, shape=(10**12,),
                                      dtype=np.float32, chunks=(65536,)),
    "claims_5e10": lambda f: _replace(f, "ldv/velocity", None, shape=(5 * 10**10,),
                                      dtype=np.float32, chunks=(65536,)),
    "claims_5e10_contiguous": lambda f: _replace(f, "ldv/velocity", None,
                                                 shape=(5 * 10**10,), dtype=np.float32),
    "ldv_is_group": lambda f: (f["ldv"].__delitem__("velocity"),
                               f["ldv"].create_group("velocity")),
    "empty_ldv": lambda f: _replace(f, "ldv/velocity", np.zeros(0, np.float32)),
    "body_1d": lambda f: _replace(f, "ldv/body_acceleration", np.zeros(1000)),
    "huge_event_list": lambda f: _replace(f, "camera/sleeper_times_s", None,
                                          shape=(10**9,), dtype=np.float64, chunks=(4096,)),
    # issue 19: compressed data with chunks missing, text attributes that are not UTF-8
    "gzip_half_stored": lambda f: _keep_chunks(f, "ldv/velocity", {0, 2}, "gzip"),
    "lzf_body_half_stored": lambda f: _keep_chunks(f, "ldv/body_acceleration", {1, 3}, "lzf"),
    "gzip_claims_1e10": lambda f: _replace(f, "ldv/velocity", None, shape=(10**10,),
                                           dtype=np.float32, chunks=(65536,),
                                           compression="gzip"),
    "units_not_utf8": lambda f: f["ldv/velocity"].attrs.__setitem__("units",
                                                                    np.bytes_(b"\xffm/s")),
    "id_not_utf8": lambda f: f.attrs.__setitem__("recording_id", np.bytes_(b"run-\xff\xfe")),
    "metadata_not_utf8": lambda f: f["metadata"].attrs.__setitem__("operator",
                                                                   np.bytes_(b"\xe9")),
    "history_not_json": lambda f: f.attrs.__setitem__("history_json", "[{not json"),
}


def _keep_chunks(f, name, keep, compression, rows=65536):
    """Rewrite ``name`` compressed, storing only the chunks in ``keep``."""
    data, attrs = f[name][()], dict(f[name].attrs)
    del f[name]
    ds = f.create_dataset(name, shape=data.shape, dtype=data.dtype,
                          chunks=(min(rows, len(data)), *data.shape[1:]),
                          compression=compression)
    for i in sorted(keep):
        ds[i * rows:(i + 1) * rows] = data[i * rows:(i + 1) * rows]
    ds.attrs.update(attrs)


@pytest.mark.parametrize("name", sorted(EDITS))
def test_broken_recordings_fail_cleanly_and_write_nothing(good_file, tmp_path, name):
    from railldv.io import read_recording
    from railldv.parallel import Execution
    from railldv.workflows import process_recordings

    path = _broken_copy(good_file, tmp_path, name, EDITS[name])
    with pytest.raises(RecordingError, match=str(path)):
        read_recording(path)
    out = tmp_path / "out"
    [outcome] = process_recordings([path], "ballasted", out_dir=out,
                                   execution=Execution(workers=1))
    assert outcome.status == "failed"
    assert outcome.message.startswith(str(path)) and "\n" not in outcome.message
    assert "internal error" not in outcome.message
    assert not (out / "railldv.duckdb").exists()
    assert not list(out.rglob("sleepers.parquet"))


def test_batch_goes_on_after_a_recording_id_that_is_not_utf8(good_file, tmp_path):
    from railldv.runs.batch import process_recordings

    bad = _broken_copy(good_file, tmp_path, "bad-id", EDITS["id_not_utf8"])
    first, second = process_recordings([bad, good_file], "ballasted", out_dir=tmp_path / "o")
    assert first.status == "failed" and "\n" not in first.message
    assert first.message.startswith(f"{bad}: invalid railldv recording: /: attribute "
                                    "recording_id is not valid UTF-8 text"), first.message
    assert second.status == "processed", second.message


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(["ldv/velocity", "ldv/body_acceleration"]),
       st.sampled_from([None, "gzip", "lzf"]), st.integers(1000, 300_000),
       st.sets(st.integers(0, 120), max_size=3), st.booleans())
def test_compressed_and_chunked_channels(good_file, tmp_path, name, compression, rows,
                                         dropped, shuffle):
    """Any chunking and filter: a clean RecordingError, or every sample read back equal."""
    from railldv.io import read_recording

    path = tmp_path / "chunked.h5"
    path.write_bytes(Path(good_file).read_bytes())
    with h5py.File(path, "r+") as f:
        original, attrs = f[name][()], dict(f[name].attrs)
        rows = min(rows, len(original))
        n_chunks = math.ceil(len(original) / rows)
        keep = set(range(n_chunks)) - dropped
        del f[name]
        ds = f.create_dataset(name, shape=original.shape, dtype=original.dtype,
                              chunks=(rows, *original.shape[1:]), compression=compression,
                              shuffle=shuffle and compression is not None)
        for i in sorted(keep):
            ds[i * rows:(i + 1) * rows] = original[i * rows:(i + 1) * rows]
        ds.attrs.update(attrs)
    event("chunks missing" if len(keep) < n_chunks else "fully stored")
    if len(keep) < n_chunks:
        share = math.floor(100 * len(keep) / n_chunks)
        with pytest.raises(RecordingError, match=rf"{re.escape(str(path))}: .*/{name}: "
                           rf"declares shape .* but stores only {len(keep)} of {n_chunks} chunks "
                           rf"\({share} %\); the file is truncated"):
            read_recording(path)
    else:
        for lazy in (True, False):
            back = read_recording(path, lazy=lazy)
            channel = back.ldv_velocity if name == "ldv/velocity" else back.body_acceleration
            np.testing.assert_array_equal(np.asarray(channel.data), original)


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.floats(0.0, 0.999))
def test_truncated_recordings(good_file, tmp_path, fraction):
    from railldv.io import read_recording
    from railldv.processing.pipeline import process_recording

    data = Path(good_file).read_bytes()
    path = tmp_path / "truncated.h5"
    path.write_bytes(data[: int(fraction * len(data))])
    try:
        process_recording(read_recording(path).source, "ballasted")
    except RecordingError as exc:
        assert str(path) in str(exc)
    else:  # only a cut in padding after the last byte h5py needs could still be valid
        pytest.fail(f"truncated at {fraction:.3f} but processed")


# ---------------------------------------------------------------------- readers
@FUZZ
@given(st.lists(st.text(alphabet="0123456789.,-eEnaNix \t\"", max_size=20), max_size=30))
def test_csv_with_junk_rows(tmp_path, rows):
    from railldv.io import import_recording

    sys.path.insert(0, str(Path(__file__).parent / "io"))
    from test_readers import MINIMAL

    src = tmp_path / "junk.csv"
    src.write_text("v,cam,cref,lref\n" + "\n".join(rows) + "\n")
    mapping = tmp_path / "map.toml"
    mapping.write_text(MINIMAL)
    _ok_or_railldv_error(lambda: import_recording(src, mapping))


@pytest.mark.parametrize("edit", [
    lambda m: m.replace('velocity = "v"', 'velocity = "missing"'),
    lambda m: m.replace("fs_hz = 1000", 'fs_hz = "fast"'),
    lambda m: m.replace("fs_hz = 1000", "fs_hz = -1"),
    lambda m: m.replace("[track]", "[trak]"),
    lambda m: m + "\n[[[", lambda m: "", lambda m: m.replace("0.6", "0.1")])
def test_csv_with_wrong_mapping(tmp_path, edit):
    from railldv.io import import_recording

    src = tmp_path / "ok.csv"
    src.write_text("v,cam,cref,lref\n0,0.1,0.1,0.01\n0,0.2,0.3,0.02\n0,0.3,,\n")
    sys.path.insert(0, str(Path(__file__).parent / "io"))
    from test_readers import MINIMAL

    mapping = tmp_path / "map.toml"
    mapping.write_text(edit(MINIMAL))
    with pytest.raises(RailLdvError):
        import_recording(src, mapping)


# ------------------------------------------------------------------------ store
@pytest.fixture(scope="module")
def small_db(tmp_path_factory):
    from railldv.results import run_info, sleeper_table, store_results

    db = tmp_path_factory.mktemp("db") / "r.duckdb"
    frame = sleeper_table("r1", np.arange(3), time_s=np.arange(3.0), speed_kmh=np.ones(3),
                          rms_vibration_m_s=np.ones(3), rms_noise_m_s=np.ones(3),
                          snr_db=np.zeros(3),
                          dominant_frequency_hz=np.ones(3), flags=np.zeros(3, int),
                          n_segments=np.ones(3, int), segment_duration_s=np.ones(3))
    store_results(db, frame, run_info(frame, source_path="x.h5", config_toml=""))
    return db


@FUZZ
@given(st.one_of(st.text(max_size=60), st.sampled_from([
    "DROP TABLE sleepers", "DELETE FROM sleepers", "INSERT INTO recordings VALUES (1)",
    "SELECT * FROM nope", "SELECT", ";", "CREATE TABLE t (x INT)", "ATTACH 'x.db'",
    "COPY sleepers TO '/tmp/railldv-fuzz.csv'", "PRAGMA version", "SELECT 1/0"])))
def test_query_bad_sql_never_writes(small_db, sql):
    from railldv.results import query, read_sleepers

    try:
        query(small_db, sql)
    except StoreError:
        pass
    assert len(read_sleepers(small_db)) == 3


# -------------------------------------------------------------------------- CLI
def _cli(*args: str) -> subprocess.CompletedProcess:
    src = Path(__file__).resolve().parents[1] / "src"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(src),
                                                        os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "railldv", *args], capture_output=True,
                          text=True, timeout=120, env=env)


def test_cli_process_on_non_hdf5_directory_and_missing(tmp_path):
    text = tmp_path / "notes.h5"
    text.write_text("hello\n")
    folder = tmp_path / "a-folder"
    folder.mkdir()
    proc = _cli("process", str(text), str(folder), str(tmp_path / "missing.h5"), "--out",
                str(tmp_path / "out"))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 3, proc.stderr
    assert all(line.startswith("error: ") for line in lines)
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr
    assert not (tmp_path / "out" / "railldv.duckdb").exists()


def test_cli_query_bad_sql_and_missing_db(tmp_path, small_db):
    for args in (["query", "SELEKT nothing", "--db", str(small_db)],
                 ["query", "DROP TABLE sleepers", "--db", str(small_db)],
                 ["query", "SELECT 1", "--db", str(tmp_path / "none.duckdb")]):
        proc = _cli(*args)
        assert proc.returncode != 0 and "Traceback" not in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
