"""railldv validate / calibrate on the command line: outputs and one-line errors."""

from __future__ import annotations

import subprocess
import sys

import railldv
from railldv.validation import SimulatedLabSpec, simulated_lab_recording


def _run(*args):
    return subprocess.run([sys.executable, "-m", "railldv", *args], capture_output=True,
                          text=True, timeout=300)


def test_validate_cli_outputs_and_no_trackside_note(tmp_path):
    cfg = railldv.load_config("vtrack-lab", overrides={"track.support_scatter": 0.0})
    rec = simulated_lab_recording(cfg, SimulatedLabSpec(speeds_kmh=(12.0,)))
    rec.trackside = None
    path = tmp_path / "rec.h5"
    railldv.write_recording(path, rec)
    out = tmp_path / "out"
    got = _run("validate", str(path), "--out", str(out), "--set", "track.support_scatter=0",
               "--set", "validation.max_noise_segments=8")
    assert got.returncode == 0, got.stderr
    assert "no trackside accelerometers" in got.stderr
    for name in ("validation.csv", "validation.parquet", "noise.png", "report.html",
                 "config.toml", "VERSION", "validation.json"):
        assert (out / name).is_file(), name
    assert "no trackside accelerometers" in (out / "report.html").read_text()
    # no trackside: no vibration figure and no caption for one
    assert not (out / "vibration.png").exists()
    assert "Sleeper vibration, measured vs simulated" not in (out / "report.html").read_text()
    again = _run("validate", str(path), "--out", str(out))
    assert again.returncode == 2 and "exists" in again.stderr
    cal = _run("calibrate", str(path), "--params", "k_s", "--out", str(tmp_path / "c.toml"))
    assert cal.returncode == 2 and "cannot calibrate" in cal.stderr
    assert len(cal.stderr.strip().splitlines()) == 1


def test_missing_file_one_line_error(tmp_path):
    for cmd in (["validate", str(tmp_path / "nope.h5"), "--out", str(tmp_path / "o")],
                ["calibrate", str(tmp_path / "nope.h5"), "--out", str(tmp_path / "c.toml")]):
        got = _run(*cmd)
        assert got.returncode == 2
        assert got.stderr.strip().splitlines() == [f"error: {tmp_path / 'nope.h5'}: no such file"]
