"""``railldv separate``: HDF5 in, HDF5 + PNG out; one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import railldv
from railldv.cli import app
from railldv.errors import RecordingError, StoreError

sys.path.insert(0, str(Path(__file__).parent))
from _separation_signals import FS_HZ, sleeper_signal


@pytest.fixture
def recording(tmp_path):
    path = tmp_path / "rec.h5"
    x = np.sum(sleeper_signal(1500, 9, "low"), axis=0)
    with h5py.File(path, "w") as f:
        ds = f.create_dataset("ldv/velocity", data=x)
        ds.attrs["fs_hz"] = FS_HZ
        ds.attrs["units"] = "m/s"
        f.create_dataset("other/no_rate", data=x)
        f.create_dataset("other/matrix", data=np.zeros((3, 3)))
    return path, x


def test_separate_writes_results_config_version_and_figure(recording, tmp_path):
    path, x = recording
    out = tmp_path / "res" / "sep.h5"
    result = CliRunner().invoke(app, ["separate", str(path), "--out", str(out),
                                      "--spike-percent", "20", "--f-high", "1500"])
    assert result.exit_code == 0, result.output
    assert out.with_suffix(".png").stat().st_size > 10_000
    expected = railldv.separate(x, FS_HZ, {"spike_percent": 20, "f_high_hz": 1500})
    with h5py.File(out, "r") as f:
        assert np.array_equal(f["vibration"][()], expected.vibration)
        assert np.array_equal(f["labelled"][()], expected.labelled)
        for name in ("noise", "imputed"):
            assert np.array_equal(f[name][()], getattr(expected, name))
        params = json.loads(f.attrs["params_json"])
        assert params["spike_percent"] == 20 and params["f_high_hz"] == 1500
        cfg = tomllib.loads(f.attrs["config_toml"])
        assert cfg["separation"]["f_high_hz"] == 1500
        assert f.attrs["railldv_version"] == railldv.__version__
        assert f["vibration"].attrs["units"] == "m/s"
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temp files


def test_fs_option_and_existing_output(recording, tmp_path):
    path, _ = recording
    out = tmp_path / "a.h5"
    runner = CliRunner()
    assert runner.invoke(app, ["separate", str(path), "-o", str(out), "--dataset",
                               "other/no_rate", "--fs", "100000"]).exit_code == 0
    again = runner.invoke(app, ["separate", str(path), "-o", str(out)])
    assert isinstance(again.exception, StoreError)
    assert runner.invoke(app, ["separate", str(path), "-o", str(out), "--overwrite"]).exit_code == 0


@pytest.mark.parametrize(
    ("args", "match"),
    [(["missing.h5"], "no such file"), (["REC", "--dataset", "nope"], "no dataset"),
     (["REC", "--dataset", "other/no_rate"], "--fs"),
     (["REC", "--dataset", "other/matrix"], "1-D")],
)
def test_clear_errors(recording, tmp_path, args, match):
    path, _ = recording
    args = [str(path) if a == "REC" else str(tmp_path / a) if a.endswith(".h5") else a
            for a in args]
    result = CliRunner().invoke(app, ["separate", *args, "-o", str(tmp_path / "o.h5")])
    assert isinstance(result.exception, RecordingError)
    assert match in str(result.exception)


def test_error_is_one_line_on_the_command_line(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "railldv", "separate", str(tmp_path / "none.h5"), "-o",
         str(tmp_path / "o.h5")], capture_output=True, text=True,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.strip().count("\n") == 0


@pytest.mark.parametrize(("kind", "band_hz"), [("field", (80.0, 300.0)), ("lab", (50.0, 1500.0)),
                                              ("plain", (0.0, 2000.0))])
def test_default_configuration_follows_the_kind_of_file(tmp_path, kind, band_hz):
    # A field recording is separated in the field band f_L-f_H of `ballasted` (as `railldv
    # process` does), a lab recording in vtrack-lab's, any other signal in the simulation's.
    from railldv.io import write_recording
    from railldv.synthetic.simple import (
        SimpleFieldSpec,
        SimpleLabSpec,
        simple_field_recording,
        simple_lab_recording,
    )

    path = tmp_path / "in.h5"
    if kind == "plain":
        with h5py.File(path, "w") as f:
            ds = f.create_dataset("ldv/velocity", data=np.sum(sleeper_signal(800, 9, "low"), 0))
            ds.attrs["fs_hz"] = FS_HZ
    else:
        rec = (simple_field_recording(SimpleFieldSpec(
                   n_sleepers=12, speed_min_kmh=12.0, speed_max_kmh=25.0, noise_bins=2,
                   noise_bank_pitches=4, n_references=3, seed=3))
               if kind == "field" else simple_lab_recording(SimpleLabSpec()))
        write_recording(path, rec)
    out = tmp_path / "sep.h5"
    result = CliRunner().invoke(app, ["separate", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    with h5py.File(out, "r") as f:
        params = json.loads(f.attrs["params_json"])
    assert (params["f_low_hz"], params["f_high_hz"]) == band_hz
