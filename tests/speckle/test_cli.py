"""``railldv speckle``: HDF5 with provenance, a figure, one-line errors."""

from __future__ import annotations

import tomllib

import h5py
import numpy as np
import pytest

from railldv.cli import main
from railldv.config import load_config
from railldv.speckle import simulate_speckle


def run(args):
    """main() as the console script runs it; returns the exit code."""
    with pytest.raises(SystemExit) as exc:
        main(args)
    return exc.value.code


def test_speckle_command_writes_noise_provenance_and_figure(tmp_path):
    out = tmp_path / "run" / "noise.h5"
    assert run(["speckle", "--speed", "10", "--duration", "0.01", "--seed", "3", "--task", "2",
                "--set", "speckle.cutoff_hz=80e3", "--out", str(out)]) == 0
    cfg = load_config("vtrack", overrides={"speckle.cutoff_hz": 80e3})
    with h5py.File(out) as h5:
        noise = h5["noise"][()]
        attrs = dict(h5["noise"].attrs)
    np.testing.assert_array_equal(noise, simulate_speckle(cfg, 10.0, 0.01, seed=3, task=2))
    assert attrs["fs_hz"] == 100e3 and attrs["speed_kmh"] == 10.0 and attrs["seed"] == 3
    assert attrs["unit"] == "m/s" and attrs["railldv_version"]
    assert tomllib.loads(attrs["config_toml"])["speckle"]["cutoff_hz"] == 80e3
    png = out.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # an existing result is kept unless --overwrite
    assert run(["speckle", "--speed", "10", "--duration", "0.01", "--out", str(out)]) == 2
    with h5py.File(out) as h5:
        np.testing.assert_array_equal(h5["noise"][()], noise)
    assert run(["speckle", "--speed", "10", "--duration", "0.01", "--fs", "50e3",
                "--overwrite", "--out", str(out)]) == 0
    with h5py.File(out) as h5:
        assert h5["noise"].shape == (500,) and h5["noise"].attrs["fs_hz"] == 50e3


@pytest.mark.parametrize(("args", "message"), [
    (["--speed", "0"], "speed_kmh"),
    (["--speed", "2", "--duration", "-1"], "--duration"),
    (["--speed", "2", "--fs", "0"], "--fs"),
    (["--speed", "0.3"], "internal Nyquist"),
])
def test_speckle_command_bad_input_is_one_line(tmp_path, capsys, args, message):
    assert run(["speckle", *args, "--out", str(tmp_path / "x.h5")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "x.h5").exists()
