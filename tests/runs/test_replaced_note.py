"""Reprocessing a stored recording with other settings says what it replaced (item 11)."""

from __future__ import annotations

import pytest
from _pipeline_data import SHORT, built

from railldv.parallel import Execution
from railldv.runs.replaced import changed_settings
from railldv.workflows import process_recordings


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    return built(SHORT, tmp_path_factory.mktemp("short"))[0]


def run(path, out, **kw):
    return process_recordings([path], "ballasted", out_dir=out, figures=False,
                              execution=Execution(workers=1), **kw)[0]


def test_a_replacement_names_rows_date_settings_and_the_change(short, tmp_path):
    first = run(short, tmp_path)
    assert first.status == "processed" and "replaced" not in first.message
    second = run(short, tmp_path, options={"weighting": "centre"})
    assert second.status == "processed"
    note = second.message.split("; replaced ", 1)[1]
    assert note.startswith(f"{SHORT.n_sleepers} rows of {SHORT.recording_id} processed on 20")
    assert "with adaptive weighting" in note
    assert "process.weighting: adaptive -> centre" in note
    forced = run(short, tmp_path, options={"weighting": "centre"}, force=True)
    assert "with centre weighting (same settings and file, --force)" in forced.message


def test_changed_settings_lists_only_what_differs():
    old = 'preset = "a"\n[track]\nx = 1\ny = 2\n\n[process]\nweighting = "gaussian"\n'
    new = 'preset = "a"\n[track]\nx = 1\ny = 3\n\n[process]\nweighting = "gaussian"\nz = 4\n'
    assert changed_settings(old, new) == ["process.z: (unset) -> 4", "track.y: 2 -> 3"]
