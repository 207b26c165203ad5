"""railldv study end to end: identical tables on every back-end, the report, bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
import pytest

from railldv.config import load_config
from railldv.parallel import Execution
from railldv.studies import StudySettings, compute_study

sys.path.insert(0, str(Path(__file__).parents[1]))
from _browser import render

SMALL = StudySettings(speeds_kmh=(10.0, 20.0), n_sleepers=2, spike_percents=(10.0, 25.0),
                      ar_orders=(5, 20), tuning_speeds_kmh=(20.0,), baselines=("direct",),
                      bootstrap_samples=50)
DETERMINISTIC = ["vibration_corr", "noise_corr", "vibration_rms_error_m_s", "noise_rms_error_m_s"]


def _tables(result):
    return {
        "performance": result.performance_rows,
        "snr": result.snr,
        # CPU times differ run to run; the scores must not.
        "tuning": result.tuning_rows.drop(columns=["cpu_time_s"]),
    }


@pytest.mark.slow
def test_serial_processes_and_dask_give_identical_tables():
    cfg = load_config("vtrack")
    runs = [compute_study(cfg, SMALL, ex) for ex in (
        Execution(workers=1), Execution(workers=2), Execution(dask_local=2))]
    reference = _tables(runs[0])
    # speeds x sleepers x (paper, robust default, raw, direct)
    assert len(reference["performance"]) == 2 * 2 * 4
    for other in runs[1:]:
        for name, frame in _tables(other).items():
            pd.testing.assert_frame_equal(frame, reference[name], check_exact=True)


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "railldv", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


def test_quick_study_end_to_end_and_report_renders(quick_study_dir, tmp_path):
    out = quick_study_dir
    for name in ("separation_performance.csv", "separation_performance.parquet", "tuning.csv",
                 "tuning.parquet", "snr_vs_speed.csv", "snr_vs_speed.parquet", "tuning.png",
                 "table1.png", "snr_vs_speed.png", "config.toml", "report.html"):
        assert (out / name).is_file(), name
    perf = pd.read_csv(out / "separation_performance.csv")
    for col in ("speed_kmh", "vibration_corr_mean", "vibration_corr_std", "noise_corr_mean",
                "noise_corr_std", "vibration_rms_error_m_s_mean", "noise_rms_error_m_s_mean",
                "method"):
        assert col in perf.columns
    snr = pd.read_parquet(out / "snr_vs_speed.parquet")
    assert list(snr.columns[:7]) == ["speed_kmh", "sleeper", "rms_vibration_full_m_s",
                                     "rms_vibration_ldv_m_s", "rms_noise_m_s", "snr_db",
                                     "snr_estimated_db"]
    assert len(snr) == 2 * 3
    assert load_config(out / "config.toml") == load_config("vtrack")
    assert not [p for p in out.iterdir() if p.name.startswith(".study-")]
    dom = render(out / "report.html", tmp_path / "report.png")
    assert "Optimal speed:" in dom and "paper" in dom
    assert plt.imread(tmp_path / "report.png").std() > 0.01


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--speeds", ""], "speed list is empty"),
        (["--speeds", "0,4"], "> 0 km/h"),
        (["--speeds", "-2:5:1"], "km/h"),
        (["--speeds", "1:2:1e-9"], "at most 200"),
        (["--speeds", "1:1000000:1"], "at most 200"),
        (["--speeds", ",".join(str(v) for v in range(1, 202))], "at most 200"),
        (["--speeds", "5,2000"], "at most 1000 km/h"),
        (["--sleepers", "40"], "only 25"),
        (["--scheduler", "tcp://127.0.0.1:9"], "cannot reach the Dask scheduler"),
    ],
)
def test_bad_input_is_one_line_and_no_report(tmp_path, args, needle):
    out = tmp_path / "study"
    proc = _cli("study", "--quick", "--speeds", "20", "--sleepers", "2", *args,
                "--out", str(out), cwd=tmp_path) if "--speeds" not in args else _cli(
        "study", "--quick", "--sleepers", "2", *args, "--out", str(out), cwd=tmp_path)
    assert proc.returncode != 0
    assert needle in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    assert len([ln for ln in proc.stderr.splitlines() if ln.startswith("error:")]) == 1
    assert not (out / "report.html").exists()


def test_study_settings_refuse_too_many_or_too_fast_speeds():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="at most 200"):
        StudySettings(speeds_kmh=tuple(float(v) for v in range(1, 300)))
    with pytest.raises(ValidationError, match="1000 km/h"):
        StudySettings(speeds_kmh=(5.0, 5000.0))
