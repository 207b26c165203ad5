"""The terminal line and the report of ``railldv process`` count the same sleepers (item 3),
and ``synth-recording`` names each true SNR it prints (item 13)."""

from __future__ import annotations

import html
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).parents[1]))
from _pipeline_data import SHORT, built
from typer.testing import CliRunner

from railldv.cli import app
from railldv.cli.synth_cmd import true_snr_summary
from railldv.processing.summary import headline
from railldv.results import QualityFlag
from railldv.runs.outputs import recording_dir


def _rows():
    flags = np.zeros(10, np.int64)
    flags[[0, 9]] = QualityFlag.NEAR_REFERENCE
    flags[4] = QualityFlag.NO_RESULT
    snr = np.array([50.0, -3, -2, -1, np.nan, 0, 1, 2, 3, 50.0])
    return pd.DataFrame({"flags": flags, "snr_db": snr, "speed_kmh": np.linspace(10, 20, 10)})


def test_the_headline_says_what_it_counts():
    line = headline(_rows())
    assert (line.n_sleepers, line.n_with_result, line.n_in_statistics) == (10, 9, 7)
    assert line.median_snr_db == 0.0  # over the 7, not the 9 (whose median is 1)
    text = line.text()
    assert "10 sleepers, 9 with a result; 7 in the statistics (3 without" in text
    assert "median estimated SNR of the 7 0.0 dB" in text


def test_terminal_and_report_agree(tmp_path, monkeypatch):
    source, _ = built(SHORT, tmp_path)
    monkeypatch.chdir(tmp_path)
    shutil.copy(source, "run.h5")
    result = CliRunner().invoke(app, ["process", "run.h5", "--out", "results"])
    assert result.exit_code == 0, result.output
    folder = recording_dir("results", SHORT.recording_id)
    expected = headline(pd.read_parquet(folder / "sleepers.parquet")).text()
    assert expected in " ".join(result.output.split())
    page = html.unescape((folder / "report.html").read_text(encoding="utf-8"))
    key = re.search(r'<p class="key">(.*?)</p>', page, re.S).group(1)
    assert expected[1:] in " ".join(key.split())


def test_synth_recording_prints_both_true_snrs_by_name():
    truth = {"snr_db": np.array([-17.2, -10.0, -5.4]),
             "snr_db_weighted": np.array([-20.9, -18.6, -12.1])}
    text = true_snr_summary(truth)
    assert "centre segment -17.2 to -5.4 dB (median -10.0)" in text
    assert "weighted over the paper's offset segments -20.9 to -12.1 dB (median -18.6)" in text
    assert "sleeper surface" not in text  # a truth without it does not invent it
    truth["snr_db_surface"] = np.array([-15.0, -13.5, -11.0])
    assert "on the sleeper surface -15.0 to -11.0 dB (median -13.5)" in true_snr_summary(truth)
