"""``railldv query`` prints every value whole: wrapped table or csv/markdown/json (item 14)."""

from __future__ import annotations

import io
import json
import re

import pandas as pd
import pytest
from test_store import results
from typer.testing import CliRunner

from railldv.cli import app
from railldv.results import query

LONG_SOURCE = "/data/campaign-2024/rotterdam-north/section-A/run-0001-ldv-export.h5"


@pytest.fixture
def db(tmp_path):
    from railldv.runs.outputs import save_results

    save_results(results(), out_dir=tmp_path / "out" / "rec-A", db_path=tmp_path / "r.duckdb",
                 source_path=LONG_SOURCE, config_toml="preset = 'ballasted'\n")
    return tmp_path / "r.duckdb"


def _run(*args):
    result = CliRunner().invoke(app, ["query", *args], env={"COLUMNS": "100"})
    assert result.exit_code == 0, result.output
    return result.stdout


def test_a_wide_table_wraps_long_values_instead_of_cutting_them(db):
    out = _run("SELECT * FROM recordings", "--db", str(db))
    assert "…" not in out
    # too wide for 100 columns: one block per row, each value whole on its line
    assert LONG_SOURCE in out and "complete" in out and "rec-A" in out
    assert re.search(r"n_sleepers_ok\s+│\s+40\b", out)


def test_a_narrow_result_stays_one_table(db):
    out = _run("SELECT sleeper, snr_db FROM sleepers LIMIT 2", "--db", str(db))
    assert re.search(r"sleeper\s+┃\s+snr_db", out) and "row 1" not in out


def test_csv_and_json_give_the_rows_exactly(db):
    expected = query(db, "SELECT recording_id, source_path, n_sleepers FROM recordings")
    sql = "SELECT recording_id, source_path, n_sleepers FROM recordings"
    back = pd.read_csv(io.StringIO(_run(sql, "--db", str(db), "--format", "csv")))
    pd.testing.assert_frame_equal(back, expected, check_dtype=False)
    rows = json.loads(_run(sql, "--db", str(db), "--format", "json"))
    assert rows == expected.to_dict(orient="records")


def test_markdown_is_a_pipe_table_with_every_row(db):
    text = _run("SELECT sleeper, flag_names FROM sleepers ORDER BY sleeper", "--db", str(db),
                "--format", "markdown", "--max-rows", "100")
    lines = text.strip().splitlines()
    assert lines[0] == "| sleeper | flag_names |"
    assert lines[1] == "| ---: | --- |"
    assert len(lines) == 2 + 40 and lines[2 + 5] == "| 5 | LOW_SNR |"


def test_a_machine_format_keeps_the_row_note_off_standard_output(db):
    text = _run("SELECT sleeper FROM sleepers", "--db", str(db), "--format", "csv",
                "--max-rows", "3")
    assert text.splitlines() == ["sleeper", "0", "1", "2"]


def test_an_unknown_format_is_refused(db):
    result = CliRunner().invoke(app, ["query", "SELECT 1", "--db", str(db), "--format", "xml"])
    assert result.exit_code != 0 and "--format 'xml'" in str(result.exception)


def test_the_table_follows_the_terminal_width_at_call_time(db, monkeypatch):
    # the shared console fixes its width when it is created (COLUMNS then, e.g. another
    # test's or the shell's at import); the table must follow COLUMNS when it is printed
    from rich.console import Console

    import railldv.cli.query_cmd as query_cmd

    monkeypatch.setattr(query_cmd, "console", Console(markup=False, width=60))
    out = _run("SELECT * FROM recordings", "--db", str(db))
    assert LONG_SOURCE in out
