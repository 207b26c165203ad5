"""CLI options as a newcomer reads them (issue 14, items 9 and 10)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from railldv.cli import app

COMMANDS = [["study"], ["process"], ["import"], ["synth-recording"], ["separate"], ["speckle"],
            ["validate"], ["calibrate"], ["bench"], ["query"], ["config", "show"], []]


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: " ".join(c) or "railldv")
def test_help_shows_no_value_for_on_off_options(command):
    result = CliRunner().invoke(app, [*command, "--help"], env={"COLUMNS": "140"})
    assert result.exit_code == 0, result.output
    assert "<bool>" not in result.output
    assert "--help" in result.output


def test_study_quick_is_still_a_flag(tmp_path):
    # a flag takes no value: "--quick --speeds x" fails on the speeds, not on "--quick"
    result = CliRunner().invoke(app, ["study", "--quick", "--speeds", "x", "--out",
                                      str(tmp_path / "s")])
    assert result.exit_code != 0
    assert "cannot read speeds" in str(result.exception) + result.output


def test_config_show_refuses_preset_and_config_together():
    result = CliRunner().invoke(app, ["config", "show", "--preset", "vtrack",
                                      "--config", "ballasted"])
    assert result.exit_code != 0
    assert "either --preset or --config" in str(result.exception)
    assert "vtrack" in str(result.exception) and "ballasted" in str(result.exception)


@pytest.mark.parametrize("args, preset", [(["--preset", "ballasted"], "ballasted"),
                                          (["--config", "ballasted"], "ballasted"),
                                          ([], "vtrack")])
def test_config_show_prints_the_one_asked_for(args, preset):
    result = CliRunner().invoke(app, ["config", "show", *args])
    assert result.exit_code == 0, result.output
    assert result.output.startswith(f'preset = "{preset}"')
