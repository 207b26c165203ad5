"""Drawing railldv's figures leaves matplotlib's global state as the user set it.

Run in a fresh interpreter: the user picked a backend (svg here; a notebook's would be
inline) and has pyplot loaded; railldv then writes a processed recording's report and
a ``railldv simulate`` figure. A ``matplotlib.use("Agg")`` anywhere in that path would
switch the user's backend, a pyplot figure left open would show up in their session.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image  # matplotlib's own PNG dependency

from railldv.runs.outputs import recording_dir

SCRIPT = r"""
import sys
from pathlib import Path

import pytest
from PIL import Image  # matplotlib's own PNG dependency

import matplotlib

matplotlib.use("svg")
import matplotlib.pyplot as plt

before = dict(matplotlib.rcParams)

from typer.testing import CliRunner

import railldv
from railldv.cli import app
from railldv.io import write_recording
from railldv.synthetic.simple import SimpleFieldSpec, simple_field_recording
from railldv.workflows import process_recording

out = Path(sys.argv[1])
spec = SimpleFieldSpec(n_sleepers=8, speed_min_kmh=12.0, speed_max_kmh=25.0, noise_bins=2,
                       noise_bank_pitches=2, n_references=2, recording_id="tiny", seed=3)
path = write_recording(out / "tiny.h5", simple_field_recording(spec))
process_recording(path, "ballasted", out_dir=out / "processed")
got = CliRunner().invoke(app, ["simulate", "--speed", "25", "--out", str(out / "run.h5"),
                               "--set", "simulation.x_end_m=0.5"])
assert got.exit_code == 0, got.output

assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
assert plt.get_fignums() == [], plt.get_fignums()
changed = sorted(k for k, v in matplotlib.rcParams.items() if before.get(k) != v)
assert not changed, changed
print("ok")
"""


def _env() -> dict[str, str]:
    """This checkout's sources first; no MPLBACKEND (the script picks its backend)."""
    src = Path(__file__).resolve().parents[2] / "src"
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    env["PYTHONPATH"] = os.pathsep.join([str(src), env.get("PYTHONPATH", "")])
    return env


def test_drawing_keeps_the_users_backend_and_leaves_no_pyplot_figure(tmp_path):
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path)], env=_env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().endswith("ok")
    # The work did draw (else the checks prove nothing), at the resolution it always had:
    # 120 dpi (PNG stores whole pixels per metre, hence the tolerance), run.png uncropped
    # at 9 x 6 in.
    dpi = pytest.approx((120, 120), rel=1e-3)
    for name in ("speed_spectrum.png", "speed_boxplots.png", "sleeper_details.png"):
        with Image.open(recording_dir(tmp_path / "processed", "tiny") / name) as png:
            assert png.info["dpi"] == dpi, name
    with Image.open(tmp_path / "run.png") as png:
        assert png.size == (1080, 720) and png.info["dpi"] == dpi


def test_importing_railldv_loads_no_matplotlib_until_a_figure_is_drawn():
    code = ("import sys, railldv.cli, railldv.workflows, railldv.viz.recording, "
            "railldv.viz.study, railldv.viz.validation; "
            "print('matplotlib' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"
