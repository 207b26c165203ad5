"""RNG keying, atomic writes and the CLI's error handling."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from railldv.cli import app
from railldv.errors import InvalidParameterError, StoreError
from railldv.fileio import atomic_path, write_text_atomic
from railldv.rng import generator
from railldv.units import check_speed_kmh, kmh_to_ms


def test_generator_is_keyed_by_seed_and_task():
    a = generator(3, "speckle", 4).standard_normal(8)
    assert np.array_equal(a, generator(3, "speckle", 4).standard_normal(8))
    assert not np.array_equal(a, generator(3, "speckle", 5).standard_normal(8))
    assert not np.array_equal(a, generator(4, "speckle", 4).standard_normal(8))
    assert not np.array_equal(a, generator(3, "irregularity", 4).standard_normal(8))
    # Independent of what was drawn before: no hidden global state.
    generator(0, "other").standard_normal(1000)
    assert np.array_equal(a, generator(3, "speckle", 4).standard_normal(8))
    with pytest.raises(InvalidParameterError):
        generator(-1, "x")
    with pytest.raises(InvalidParameterError):
        generator(1.5, "x")  # type: ignore[arg-type]


def test_generator_keys_are_stable_across_processes():
    code = "from railldv.rng import generator; print(generator(7, 'track', 2).integers(0, 2**62))"
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True).stdout for _ in range(2)}
    assert len(outs) == 1
    assert int(outs.pop()) == generator(7, "track", 2).integers(0, 2**62)


def test_atomic_write_keeps_old_file_on_failure(tmp_path):
    dest = tmp_path / "result.txt"
    write_text_atomic(dest, "old")
    with pytest.raises(RuntimeError), atomic_path(dest) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash mid-write")
    assert dest.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["result.txt"]
    umask = os.umask(0)
    os.umask(umask)
    assert dest.stat().st_mode & 0o777 == 0o666 & ~umask
    with pytest.raises(StoreError, match="exists"), atomic_path(dest, overwrite=False):
        pass


def test_speed_checks():
    assert kmh_to_ms(36) == pytest.approx(10.0)
    for bad in (0, -1, float("nan"), float("inf"), "fast"):
        with pytest.raises(InvalidParameterError, match="speed_kmh"):
            check_speed_kmh(bad)


def test_cli_config_show_and_errors():
    runner = CliRunner()
    result = runner.invoke(app, ["config", "show", "--preset", "vtrack"])
    assert result.exit_code == 0
    assert "rail_pad_stiffness_n_per_m = 200000000.0" in result.stdout


def test_cli_user_error_is_one_line_nonzero(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "railldv", "config", "show", "--set", "track.sleeper_spacing_m=0"],
        capture_output=True, text=True,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0
    assert "track.sleeper_spacing_m" in proc.stderr


def test_cli_prints_paths_with_brackets_verbatim(tmp_path):
    """Rich markup must never eat or choke on user text such as 'run[/data].h5'."""
    for name in ("run[/data].h5", "run[raw].h5"):
        missing = tmp_path / name
        proc = subprocess.run(
            [sys.executable, "-m", "railldv", "separate", str(missing), "--out",
             str(tmp_path / "x.h5")], capture_output=True, text=True,
        )
        assert proc.returncode == 2
        assert "Traceback" not in proc.stderr
        assert str(missing) in proc.stderr
