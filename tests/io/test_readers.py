"""Readers: CSV, NI TDMS, MATLAB 7.2 and 7.3, HDF5 sources -> canonical recording, same arrays."""

from __future__ import annotations

import subprocess
import sys

import h5py
import numpy as np
import pandas as pd
import pytest
import scipy.io
from nptdms import ChannelObject, TdmsWriter

from railldv.errors import ConfigError, RecordingError
from railldv.io import convert_recording, import_recording, load_mapping, read_recording

FS_HZ = 2000.0
N = 6000
T0_S = 0.1
VOLT_TO_MM_S = 5.0  # LDV sensitivity: 5 mm/s per V


@pytest.fixture(scope="module")
def raw():
    """Source-side arrays in source units (V, g, deg, ms) and the canonical expectation."""
    rng = np.random.default_rng(42)  # test data only; library code uses railldv.rng
    volts = rng.standard_normal(N)
    acc_g = rng.standard_normal((N, 2)) * 0.1
    side = rng.standard_normal((N, 2))
    angle_deg = np.linspace(0.0, 400.0, N)
    cam_sleepers_ms = np.sort(rng.uniform(200, 2900, 12)) + np.arange(12) * 1e-3
    cam_refs_ms = cam_sleepers_ms[[1, 5, 9]]
    ldv_refs_ms = cam_refs_ms + 37.0
    return {
        "volts": volts, "acc_g": acc_g, "side": side, "angle_deg": angle_deg,
        "time_s": T0_S + np.arange(N) / FS_HZ, "cam_sleepers_ms": cam_sleepers_ms,
        "cam_refs_ms": cam_refs_ms, "ldv_refs_ms": ldv_refs_ms,
    }


def _mapping(path, fs_line, names):
    path.write_text(f"""
recording_id = "src-test"
[ldv]
velocity = "{names['vel']}"
{fs_line}
units = "mm/s"
scale = {VOLT_TO_MM_S}
reference_times = "{names['ldv_refs']}"
reference_units = "ms"
[camera]
sleeper_times = "{names['cam_sleepers']}"
reference_times = "{names['cam_refs']}"
units = "ms"
[track]
sleeper_spacing_m = 0.6
sleeper_width_m = 0.22
[body_acceleration]
channels = {names['acc']}
{fs_line}
units = "g"
[trackside]
channels = {names['side']}
sleeper_indices = [3, 7]
{fs_line}
[encoder]
angle = "{names['angle']}"
{fs_line}
units = "deg"
radius_m = 1.5
laser_offset_m = 0.063
[metadata]
operator = "test"
section = 2
""")
    return path


def _check(rec, raw, *, t0_s):
    vel = rec.ldv_velocity
    np.testing.assert_allclose(np.asarray(vel.data[:]), raw["volts"] * VOLT_TO_MM_S * 1e-3,
                               rtol=1e-12)
    assert vel.fs_hz == pytest.approx(FS_HZ, rel=1e-9)
    assert vel.t0_s == pytest.approx(t0_s, abs=1e-12)
    np.testing.assert_allclose(np.asarray(rec.body_acceleration.data[:]),
                               raw["acc_g"] * 9.80665, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(rec.trackside.acceleration.data[:]), raw["side"],
                               rtol=1e-12)
    np.testing.assert_array_equal(rec.trackside.sleeper_indices, [3, 7])
    np.testing.assert_allclose(np.asarray(rec.encoder.angle.data[:]),
                               np.deg2rad(raw["angle_deg"]), rtol=1e-12)
    assert rec.encoder.geometry.radius_m == 1.5
    assert rec.encoder.geometry.laser_offset_m == 0.063
    np.testing.assert_allclose(rec.camera_sleeper_times_s, raw["cam_sleepers_ms"] * 1e-3,
                               rtol=1e-14)
    np.testing.assert_allclose(rec.camera_reference_times_s, raw["cam_refs_ms"] * 1e-3,
                               rtol=1e-14)
    np.testing.assert_allclose(rec.ldv_reference_times_s, raw["ldv_refs_ms"] * 1e-3,
                               rtol=1e-14)
    assert rec.track.sleeper_spacing_m == 0.6 and rec.track.sleeper_width_m == 0.22
    assert rec.recording_id == "src-test"
    assert rec.metadata["operator"] == "test" and rec.metadata["section"] == 2


def _convert_and_check(tmp_path, src, mapping, raw, *, t0_s, fmt):
    out = tmp_path / "canonical.h5"
    rec = convert_recording(src, mapping, out)
    _check(rec, raw, t0_s=t0_s)
    _check(read_recording(out, lazy=False), raw, t0_s=t0_s)
    assert rec.metadata["source_format"] == fmt
    assert rec.history[0]["step"] == "import"
    _check(import_recording(src, mapping), raw, t0_s=t0_s)


def test_csv_round_trip_with_ragged_columns(tmp_path, raw):
    cols = {"t": raw["time_s"], "LDV_vel": raw["volts"], "acc1": raw["acc_g"][:, 0],
            "acc2": raw["acc_g"][:, 1], "side1": raw["side"][:, 0], "side2": raw["side"][:, 1],
            "angle": raw["angle_deg"], "cam_sleepers": raw["cam_sleepers_ms"],
            "cam_refs": raw["cam_refs_ms"], "ldv_refs": raw["ldv_refs_ms"]}
    frame = pd.DataFrame({k: pd.Series(v) for k, v in cols.items()})  # ragged -> NaN tail
    src = tmp_path / "run.csv"
    frame.to_csv(src, index=False, na_rep="")
    names = {"vel": "LDV_vel", "acc": '["acc1", "acc2"]', "side": '["side1", "side2"]',
             "angle": "angle", "cam_sleepers": "cam_sleepers", "cam_refs": "cam_refs",
             "ldv_refs": "ldv_refs"}
    mapping = _mapping(tmp_path / "map.toml", 'fs_from = "t"', names)
    _convert_and_check(tmp_path, src, mapping, raw, t0_s=T0_S, fmt="csv")


def test_tdms_round_trip_with_waveform_properties(tmp_path, raw):
    wf = {"wf_increment": 1.0 / FS_HZ, "wf_start_offset": T0_S}
    src = tmp_path / "run.tdms"
    with TdmsWriter(src) as writer:
        writer.write_segment([
            ChannelObject("LDV", "velocity", raw["volts"], properties=wf),
            ChannelObject("Body", "acc1", raw["acc_g"][:, 0], properties=wf),
            ChannelObject("Body", "acc2", raw["acc_g"][:, 1], properties=wf),
            ChannelObject("Trackside", "s1", raw["side"][:, 0], properties=wf),
            ChannelObject("Trackside", "s2", raw["side"][:, 1], properties=wf),
            ChannelObject("Rig", "angle", raw["angle_deg"], properties=wf),
            ChannelObject("Camera", "sleepers", raw["cam_sleepers_ms"]),
            ChannelObject("Camera", "refs", raw["cam_refs_ms"]),
            ChannelObject("Sync", "ldv_refs", raw["ldv_refs_ms"]),
        ])
    names = {"vel": "LDV/velocity", "acc": '["Body/acc1", "Body/acc2"]',
             "side": '["Trackside/s1", "Trackside/s2"]', "angle": "Rig/angle",
             "cam_sleepers": "Camera/sleepers", "cam_refs": "Camera/refs",
             "ldv_refs": "Sync/ldv_refs"}
    mapping = _mapping(tmp_path / "map.toml", "", names)  # rate from wf_increment
    _convert_and_check(tmp_path, src, mapping, raw, t0_s=T0_S, fmt="tdms")


MAT_NAMES = {"vel": "ldv.vel", "acc": '["acc"]', "side": '["side"]', "angle": "angle",
             "cam_sleepers": "cam.sleepers", "cam_refs": "cam.refs", "ldv_refs": "ldv.refs"}


def test_mat_v72_round_trip(tmp_path, raw):
    src = tmp_path / "run.mat"
    scipy.io.savemat(src, {
        "ldv": {"vel": raw["volts"][:, None], "fs": FS_HZ, "refs": raw["ldv_refs_ms"]},
        "acc": raw["acc_g"], "side": raw["side"].T,  # channels as rows: longer axis wins
        "angle": raw["angle_deg"][None, :],
        "cam": {"sleepers": raw["cam_sleepers_ms"], "refs": raw["cam_refs_ms"]},
    }, format="5")
    mapping = _mapping(tmp_path / "map.toml", 'fs_from = "ldv.fs"', MAT_NAMES)
    _convert_and_check(tmp_path, src, mapping, raw, t0_s=0.0, fmt="mat")


def test_mat_v73_round_trip(tmp_path, raw):
    """v7.3 is HDF5 with a 512-byte MATLAB header; arrays are stored column-major."""
    src = tmp_path / "run73.mat"
    with h5py.File(src, "w", userblock_size=512) as f:
        def put(name, array):
            ds = f.create_dataset(name, data=np.asarray(array, float).T)  # MATLAB layout
            ds.attrs["MATLAB_class"] = np.bytes_("double")
        put("ldv/vel", raw["volts"][:, None])
        put("ldv/t", raw["time_s"][:, None])
        put("ldv/refs", raw["ldv_refs_ms"][None, :])
        put("acc", raw["acc_g"])
        put("side", raw["side"])
        put("angle", raw["angle_deg"][:, None])
        put("cam/sleepers", raw["cam_sleepers_ms"][:, None])
        put("cam/refs", raw["cam_refs_ms"][:, None])
    with open(src, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: test HDF5 schema 1.00 .")
    mapping = _mapping(tmp_path / "map.toml", 'fs_from = "ldv.t"', MAT_NAMES)
    _convert_and_check(tmp_path, src, mapping, raw, t0_s=T0_S, fmt="mat")


def test_hdf5_round_trip_with_rate_attributes(tmp_path, raw):
    src = tmp_path / "run.hdf5"
    with h5py.File(src, "w") as f:
        for name, key in (("ldv/velocity", "volts"), ("body/acc", "acc_g"),
                          ("side/acc", "side"), ("rig/angle", "angle_deg")):
            ds = f.create_dataset(name, data=raw[key])
            ds.attrs.update(fs_hz=FS_HZ, t0_s=T0_S)
        for name in ("cam_sleepers_ms", "cam_refs_ms", "ldv_refs_ms"):
            f[f"events/{name}"] = raw[name]
    names = {"vel": "ldv/velocity", "acc": '["body/acc"]', "side": '["side/acc"]',
             "angle": "rig/angle", "cam_sleepers": "events/cam_sleepers_ms",
             "cam_refs": "events/cam_refs_ms", "ldv_refs": "/events/ldv_refs_ms"}
    mapping = _mapping(tmp_path / "map.toml", "", names)  # rate from the fs_hz attributes
    _convert_and_check(tmp_path, src, mapping, raw, t0_s=T0_S, fmt="hdf5")


# ----------------------------------------------------------------------- bad input
def _minimal_csv(tmp_path, **overrides):
    cols = {"v": np.zeros(100), "cam": [0.1, 0.2, 0.3], "cref": [0.1, 0.3],
            "lref": [0.01, 0.02]}
    cols.update(overrides)
    src = tmp_path / "min.csv"
    pd.DataFrame({k: pd.Series(v) for k, v in cols.items()}).to_csv(src, index=False)
    return src


MINIMAL = """[ldv]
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


def test_mapping_errors_name_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(MINIMAL.replace("fs_hz = 1000", "fs_hz = 1000\nsampling = 3"))
    with pytest.raises(ConfigError, match=r"bad\.toml: invalid import mapping: ldv\.sampling: "
                       "unknown key"):
        load_mapping(bad)
    bad.write_text(MINIMAL.replace("fs_hz = 1000", 'fs_hz = 1000\nfs_from = "t"'))
    with pytest.raises(ConfigError, match="give fs_hz or fs_from, not both"):
        load_mapping(bad)
    bad.write_text(MINIMAL.replace("sleeper_width_m = 0.22", "sleeper_width_m = 0.9"))
    with pytest.raises(ConfigError, match=r"track: .*sleeper_width_m must be smaller"):
        load_mapping(bad)
    bad.write_text(MINIMAL + '[body_acceleration]\nchannels = []\n')
    with pytest.raises(ConfigError, match=r"body_acceleration\.channels"):
        load_mapping(bad)
    bad.write_text("[ldv\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_mapping(bad)


def test_source_errors_name_file_and_channel(tmp_path):
    mapping = tmp_path / "map.toml"
    mapping.write_text(MINIMAL.replace('velocity = "v"', 'velocity = "LDV"'))
    src = _minimal_csv(tmp_path)
    with pytest.raises(RecordingError, match=r"min\.csv: ldv\.velocity: channel 'LDV' not "
                       r"found; the file has: 'v', 'cam'"):
        import_recording(src, mapping)
    mapping.write_text(MINIMAL)
    src = _minimal_csv(tmp_path, cam=["0.1", "oops", "0.3"])
    with pytest.raises(RecordingError, match=r"camera\.sleeper_times: column 'cam' row 2 "
                       "holds 'oops'"):
        import_recording(src, mapping)
    mapping.write_text(MINIMAL.replace("fs_hz = 1000", 'fs_from = "t"'))
    src = _minimal_csv(tmp_path, t=np.r_[np.arange(50), np.arange(60, 110)] * 1e-3)
    with pytest.raises(RecordingError, match="time channel 't' is not uniformly sampled"):
        import_recording(src, mapping)
    with pytest.raises(RecordingError, match=r"unknown source format .\.dat."):
        import_recording(tmp_path / "x.dat", minimal_mapping(tmp_path))


def test_tdms_non_numeric_channel(tmp_path):
    src = tmp_path / "stamps.tdms"
    stamps = np.datetime64("2024-01-01T00:00:00") + np.arange(100) * np.timedelta64(1, "ms")
    with TdmsWriter(src) as writer:
        writer.write_segment([ChannelObject("g", "v", np.zeros(100)),
                              ChannelObject("g", "t", stamps)])
    mapping = tmp_path / "map.toml"
    mapping.write_text(MINIMAL.replace('velocity = "v"', 'velocity = "g/v"')
                       .replace("fs_hz = 1000", 'fs_from = "g/t"'))
    with pytest.raises(RecordingError, match=r"ldv\.fs_from: channel 'g/t' holds "
                       r"datetime64\[us\] values, not numbers"):
        import_recording(src, mapping)


def minimal_mapping(tmp_path):
    path = tmp_path / "minimal.toml"
    path.write_text(MINIMAL)
    return path


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "railldv", *args], capture_output=True,
                          text=True, timeout=120)


def test_import_command(tmp_path):
    src = _minimal_csv(tmp_path)
    mapping = minimal_mapping(tmp_path)
    out = tmp_path / "rec.h5"
    ok = _cli("import", str(src), "--mapping", str(mapping), "--out", str(out))
    assert ok.returncode == 0, ok.stderr
    assert "recording 'min'" in ok.stdout and "3 sleepers" in ok.stdout
    assert "clock sync mean-offset: offset -185.000 ms" in ok.stdout
    assert read_recording(out).n_sleepers == 3
    again = _cli("import", str(src), "--mapping", str(mapping), "--out", str(out))
    assert again.returncode == 2
    assert again.stderr.strip().splitlines() == [f"error: {out} exists; pass --force to "
                                                 "replace it"]
    forced = _cli("import", str(src), "--mapping", str(mapping), "--out", str(out), "--force",
                  "--id", "renamed")
    assert forced.returncode == 0, forced.stderr
    assert read_recording(out).recording_id == "renamed"
    bad = _cli("import", str(tmp_path / "missing.csv"), "--mapping", str(mapping), "--out",
               str(tmp_path / "new.h5"))
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1
    assert "missing.csv: no such source file" in bad.stderr
    assert not (tmp_path / "new.h5").exists()


def test_import_command_without_camera(tmp_path):
    src = _minimal_csv(tmp_path, level=np.full(100, 40.0))
    mapping = tmp_path / "free.toml"
    mapping.write_text(MINIMAL.replace('reference_times = "lref"\n', 'signal_level = "level"\n'
                                       'signal_level_scale = 0.01\n')
                       .replace('[camera]\nsleeper_times = "cam"\nreference_times = "cref"\n',
                                ""))
    out = tmp_path / "free.h5"
    ok = _cli("import", str(src), "--mapping", str(mapping), "--out", str(out))
    assert ok.returncode == 0, ok.stderr
    assert "no camera (camera-free" in ok.stdout and "with its signal level" in ok.stdout
    assert "0 reference objects" in ok.stdout and "clock sync" not in ok.stdout
    rec = read_recording(out, lazy=False)
    assert not rec.has_camera and rec.ldv_reference_times_s is None
    np.testing.assert_allclose(np.asarray(rec.signal_level.data), 0.4, rtol=1e-6)


@pytest.mark.parametrize("binary", [0, 1], ids=["uff58-text", "uff58b-binary"])
def test_uff58_round_trip(tmp_path, raw, binary):
    """Universal File Format 58 (written by pyuff, as vibrometer software exports it)."""
    import pyuff

    from railldv.io.uff import UffSource

    if not binary:  # text UFF58 keeps 12 significant digits (%20.11e): send what it keeps
        raw = {k: np.vectorize(lambda v: float(f"{v:.11e}"))(v) if k != "time_s" else v
               for k, v in raw.items()}
    records = [("LDV velocity", raw["volts"], "V"), ("acc1", raw["acc_g"][:, 0], "g"),
               ("acc2", raw["acc_g"][:, 1], "g"), ("side1", raw["side"][:, 0], "m/s^2"),
               ("side2", raw["side"][:, 1], "m/s^2"), ("angle", raw["angle_deg"], "deg")]
    events = [("cam sleepers", raw["cam_sleepers_ms"]), ("cam refs", raw["cam_refs_ms"]),
              ("ldv refs", raw["ldv_refs_ms"])]
    src = tmp_path / "run.uff"
    sets = []
    for node, (label, data, units) in enumerate(records, start=1):
        sets.append(pyuff.prepare_58(
            binary=binary, id1=label, func_type=1, rsp_node=node, rsp_dir=3, ref_node=0,
            ref_dir=0, ord_data_type=4, num_pts=len(data), abscissa_spacing=1,
            orddenom_spec_data_type=0, z_axis_spec_data_type=0,
            abscissa_min=T0_S, abscissa_inc=1.0 / FS_HZ, abscissa_axis_units_lab="s",
            ordinate_axis_units_lab=units, data=np.asarray(data, float),
            x=T0_S + np.arange(len(data)) / FS_HZ))
    for node, (label, data) in enumerate(events, start=len(records) + 1):
        sets.append(pyuff.prepare_58(
            binary=binary, id1=label, func_type=1, rsp_node=node, rsp_dir=3, ref_node=0,
            ref_dir=0, ord_data_type=4, num_pts=len(data), abscissa_spacing=1,
            orddenom_spec_data_type=0, z_axis_spec_data_type=0,
            abscissa_min=0.0, abscissa_inc=1.0, ordinate_axis_units_lab="ms",
            data=np.asarray(data, float), x=np.arange(len(data), dtype=float)))
    pyuff.UFF(str(src)).write_sets(sets, mode="add")
    names = {"vel": "LDV velocity", "acc": '["acc1", "acc2"]', "side": '["4:3", "#4"]',
             "angle": "angle", "cam_sleepers": "cam sleepers", "cam_refs": "cam refs",
             "ldv_refs": "ldv refs"}
    mapping = _mapping(tmp_path / "map.toml", "", names)  # rate and start from the records
    _convert_and_check(tmp_path, src, mapping, raw, t0_s=T0_S, fmt="uff")
    source = UffSource(src)
    assert source.units_label("LDV velocity") == "V"
    assert source.rate_hint("acc1") == (pytest.approx(FS_HZ), T0_S)
    with pytest.raises(RecordingError, match=r"channel 'velocity' not found; the file has: "
                                             r"'LDV velocity', '1:3', '#0'"):
        source.channel("velocity", "ldv.velocity")


def test_chainage_from_the_mapping(tmp_path):
    """Track attrs and a per-sleeper chainage channel reach the recording and its file."""
    t = np.arange(4000) / 2000.0
    cam = np.array([0.2, 0.5, 0.8, 1.1, 1.4])
    frame = pd.DataFrame({k: pd.Series(v) for k, v in {
        "v": 1e-3 * np.sin(t), "cam": cam, "refs": cam[[0, 4]],
        "km_m": [5000.0, 4999.4, 4998.8, 4998.2, 4997.6]}.items()})
    src = tmp_path / "run.csv"
    frame.to_csv(src, index=False, na_rep="")
    text = ('[ldv]\nvelocity = "v"\nfs_hz = 2000\nreference_times = "refs"\n'
            '[camera]\nsleeper_times = "cam"\nreference_times = "refs"\n'
            '[track]\nsleeper_spacing_m = 0.6\nsleeper_width_m = 0.22\n'
            'chainage_start_m = 5000.0\ndirection = -1\n')
    (tmp_path / "a.toml").write_text(text)
    rec = convert_recording(src, tmp_path / "a.toml", tmp_path / "a.h5")
    assert rec.track.chainage_start_m == 5000.0 and rec.track.direction == -1
    np.testing.assert_allclose(rec.chainage_m(), 5000.0 - 0.6 * np.arange(5))
    (tmp_path / "b.toml").write_text(text.replace(
        '[track]', 'sleeper_chainage = "km_m"\n[track]').replace("direction = -1\n", ""))
    rec = convert_recording(src, tmp_path / "b.toml", tmp_path / "b.h5")
    np.testing.assert_array_equal(rec.sleeper_chainage_m, frame["km_m"].dropna())
    np.testing.assert_array_equal(rec.chainage_m(), frame["km_m"].dropna())  # it wins
    with h5py.File(tmp_path / "b.h5", "r+") as f:  # a register that turns back is refused
        f["camera/sleeper_chainage_m"][2] = 5001.0
    with pytest.raises(RecordingError, match=r"sleeper_chainage_m: positions must increase "
                                             r"or decrease strictly"):
        read_recording(tmp_path / "b.h5")
