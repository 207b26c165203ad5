"""Every link of every report is relative to the report's own folder (issue 14, item 1)."""

from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[1]))
from _pipeline_data import SHORT, built
from typer.testing import CliRunner

from railldv.cli import app
from railldv.report.html import Report
from railldv.runs.outputs import recording_dir

_SRC = re.compile(r'<img src="([^"]+)"')


def _broken_links(report: Path) -> list[str]:
    sources = _SRC.findall(report.read_text(encoding="utf-8"))
    assert sources, f"{report} shows no figure"
    return [s for s in sources if s.startswith("/") or not (report.parent / s).is_file()]


def test_process_with_a_relative_out_links_figures_beside_the_report(tmp_path, monkeypatch):
    source, _ = built(SHORT, tmp_path)
    monkeypatch.chdir(tmp_path)
    shutil.copy(source, "run.h5")
    result = CliRunner().invoke(app, ["process", "run.h5", "--out", "results"])
    assert result.exit_code == 0, result.output
    report = recording_dir("results", SHORT.recording_id) / "report.html"
    assert _broken_links(report) == []
    # the folder still works once moved
    moved = tmp_path / "elsewhere"
    shutil.move(str(report.parent), moved)
    assert _broken_links(moved / "report.html") == []


@pytest.mark.parametrize("figure", ["out/run/a.png", "ABS"])
def test_figure_paths_relative_to_the_cwd_or_absolute_become_folder_relative(
        tmp_path, monkeypatch, figure):
    monkeypatch.chdir(tmp_path)
    folder = Path("out/run")
    folder.mkdir(parents=True)
    (folder / "a.png").write_bytes(b"")
    path = (tmp_path / folder / "a.png") if figure == "ABS" else Path(figure)
    html = Report("t").figure(path, "a", relative_to=folder).render()
    assert '<img src="a.png"' in html
