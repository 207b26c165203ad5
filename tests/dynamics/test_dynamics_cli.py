"""``railldv simulate``: the README's first command, outputs and errors."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from railldv.cli import app
from railldv.synthetic.trackrun import read_track_run

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _env() -> dict[str, str]:
    """This checkout's sources first, whatever railldv the interpreter has installed."""
    src = Path(__file__).resolve().parents[2] / "src"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    env["PYTHONPATH"] = os.pathsep.join([str(src), env.get("PYTHONPATH", "")])
    return env


def test_readme_first_command_writes_run_h5_and_png(tmp_path):
    env = _env()
    proc = subprocess.run(
        [sys.executable, "-m", "railldv", "simulate", "--speed", "10", "--out", "quick-run"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    run = read_track_run(tmp_path / "quick-run" / "run.h5")
    assert run.speed_kmh == 10.0 and run.config.preset == "vtrack"
    assert run.x_contact[-1] == run.config.track.rail_length_m
    assert (tmp_path / "quick-run" / "run.png").read_bytes().startswith(PNG_MAGIC)
    assert "run.h5" in proc.stdout


def test_out_file_seed_and_overrides(tmp_path):
    out = tmp_path / "passes" / "fast.h5"
    result = CliRunner().invoke(app, [
        "simulate", "--speed", "25", "--out", str(out), "--seed", "7",
        "--set", "simulation.x_end_m=0.5", "--set", "track.support_scatter=0",
    ])
    assert result.exit_code == 0, result.output
    run = read_track_run(out)
    assert run.seed == 7 and run.config.track.support_scatter == 0
    assert np.all(run.supports.rail_pad_stiffness_n_per_m == 200e6)
    assert out.with_suffix(".png").read_bytes().startswith(PNG_MAGIC)


def test_bad_speed_is_one_line_and_exit_code_two(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "railldv", "simulate", "--speed", "-5", "--out", str(tmp_path)],
        capture_output=True, text=True, env=_env(),
    )
    assert proc.returncode == 2
    assert "speed_kmh" in proc.stderr and "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0
    assert not (tmp_path / "run.h5").exists()


def test_receptance_command_writes_the_table_and_figure(tmp_path):
    import pandas as pd

    from railldv.config import load_config
    from railldv.dynamics.receptance import track_receptance

    out = tmp_path / "rec"
    result = CliRunner().invoke(app, ["receptance", "-o", str(out), "--x", "1.5096",
                                      "--f-min", "50", "--f-max", "3000", "--n-freq", "20"])
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "receptance.csv")
    expected = track_receptance(load_config("vtrack"), table["frequency_hz"].to_numpy(), 1.5096)
    np.testing.assert_allclose(table["db_re_1m_per_n_x1.5096"], expected.magnitude_db[:, 0])
    assert (out / "receptance.png").read_bytes().startswith(PNG_MAGIC)
    bad = subprocess.run([sys.executable, "-m", "railldv", "receptance", "-o", str(out),
                          "--x", "99"], env=_env(), capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "inside the rail" in bad.stderr
    assert "Traceback" not in bad.stderr
