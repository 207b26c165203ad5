"""railldv assess on results stores: files, the condition table, other lines, missing rows."""

from __future__ import annotations

import sys
from pathlib import Path

import duckdb
import pandas as pd
import pytest

from railldv.cli import main
from railldv.config import load_config
from railldv.fileio import write_table
from railldv.results import run_info, store_results, write_sleeper_files
from railldv.results.schema import check_sleeper_table

sys.path.insert(0, str(Path(__file__).parent))
from _runs import BANDS, line_truth, run_table


def write_store(folder: Path, frame: pd.DataFrame, spacing_m: float = 0.6) -> None:
    """A results folder as railldv process leaves it: database rows, sleeper and spectral
    files in the recording's folder, the configuration in the recordings row."""
    config = load_config("ballasted", {"track.sleeper_spacing_m": spacing_m})
    sleepers = check_sleeper_table(frame)
    rec_folder = folder / f"{frame['recording_id'].iloc[0]}-0000"
    run = run_info(sleepers, source_path="synthetic", config_toml=config.to_toml(),
                   folder=rec_folder.name)
    write_sleeper_files(rec_folder, sleepers, run)
    write_table(frame[["recording_id", "sleeper", "centroid_hz", *BANDS]], rec_folder,
                "spectral_features")
    store_results(folder / "railldv.duckdb", sleepers, run)


def run_cli(*args: str) -> int:
    try:
        main(list(args))
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


@pytest.fixture
def line(tmp_path):
    truth = line_truth(40, seed=12)
    truth["level_db"][20] += 10.0
    full = run_table(truth, seed=1, recording_id="run-a")
    gap = run_table(truth, seed=2, recording_id="run-b")
    gap = gap[(gap["sleeper"] < 5) | (gap["sleeper"] > 9)]  # sleepers 5-9 missing
    write_store(tmp_path / "a", full)
    write_store(tmp_path / "b", gap)
    other = run_table(line_truth(30, seed=13), seed=3, recording_id="other-line")
    write_store(tmp_path / "c", other, spacing_m=0.65)
    return tmp_path


def test_assess_writes_the_tables_figures_report_and_the_condition_table(line, capsys):
    out = line / "out"
    code = run_cli("assess", str(line / "a"), str(line / "b"), str(line / "c"),
                   "--out", str(out))
    printed = capsys.readouterr().out
    assert code == 0
    table = pd.read_csv(out / "condition.csv")
    assert table.equals(pd.read_parquet(out / "condition.parquet").pipe(
        lambda f: f.astype(table.dtypes.to_dict())))
    for column in ("chainage_m", "n_recordings", "anomaly_score", "flagged", "reason"):
        assert column in table
    assert len(table) == 40
    assert table.loc[5:9, "n_recordings"].eq(1).all() and table["n_recordings"].max() == 2
    top = table.loc[table["anomaly_score"].idxmax()]
    assert top["chainage_m"] == pytest.approx(12.0) and top["flagged"]
    assert "other-line" in printed and "another line" in printed
    assert "12.00 m" in printed
    html = (out / "report.html").read_text()
    assert html.index("sleepers to inspect") < html.index("How sure")
    assert "12" in html[: html.index("How sure")]
    for png in ("condition_line.png", "flagged_features.png"):
        assert (out / png).stat().st_size > 10_000
    with duckdb.connect(str(line / "a" / "railldv.duckdb"), read_only=True) as con:
        stored = con.execute("SELECT chainage_m, flagged FROM condition ORDER BY chainage_m"
                             ).fetchdf()
    assert len(stored) == 40 and stored["flagged"].sum() == table["flagged"].sum()


def test_assess_of_a_folder_without_results_is_one_line_and_exit_2(tmp_path, capsys):
    code = run_cli("assess", str(tmp_path), "--out", str(tmp_path / "out"))
    assert code == 2
    err = capsys.readouterr().err
    assert "no results database" in err and "Traceback" not in err


def test_assess_refuses_a_bad_option(line, capsys):
    code = run_cli("assess", str(line / "a"), "--out", str(line / "o"),
                   "--false-flag-rate", "2")
    assert code == 2
    assert "false_flag_rate" in capsys.readouterr().err
