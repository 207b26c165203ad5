"""A study's warnings go into its log (study.json), not the terminal (issue 19, item 7).

The mechanism is the one ``railldv process`` uses for ``processing.json``
(:mod:`railldv.runs.warning_log`): warnings of the tasks are recorded where the tasks
run (in pool workers too) and come back as lines; those of the driver (aggregation,
drawing) are recorded around the run.
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

from railldv.config import load_config
from railldv.parallel import Execution, run_tasks
from railldv.report import study as report_study
from railldv.runs.warning_log import Capturing, warning_lines
from railldv.studies import StudySettings, runner
from railldv.workflows import run_study

sys.path.insert(0, str(Path(__file__).parents[1]))
import _tasks
from _tasks import noisy_speed_task, warn_twice

LINE = next(i for i, line in enumerate(Path(_tasks.__file__).read_text().splitlines(), 1)
            if "overflow encountered in task" in line)

TINY = StudySettings(speeds_kmh=(10.0, 20.0), n_sleepers=1, spike_percents=(25.0,),
                     ar_orders=(20,), tuning_speeds_kmh=(), baselines=(),
                     bootstrap_samples=10)
TASK_LINE = "UserWarning: Maximum Likelihood optimization failed to converge"


def _noisy_figures(monkeypatch):
    original = report_study.save_figure

    def save_figure(fig, path, **kw):
        warnings.warn("Glyph 26085 missing from font(s) DejaVu Sans.", UserWarning,
                      stacklevel=1)
        return original(fig, path, **kw)

    monkeypatch.setattr(report_study, "save_figure", save_figure)


def _log(out: Path) -> list[str]:
    return json.loads((out / "study.json").read_text(encoding="utf-8"))["warnings"]


def test_serial_study_warnings_are_in_study_json_not_the_terminal(tmp_path, monkeypatch,
                                                                   capfd):
    monkeypatch.setattr(runner, "run_speed_task", noisy_speed_task)
    _noisy_figures(monkeypatch)
    with warnings.catch_warnings(record=True) as escaped:
        warnings.simplefilter("always")
        result = run_study(load_config("vtrack"), TINY, tmp_path / "study",
                           Execution(workers=1))
    assert not escaped
    assert "Warning" not in capfd.readouterr().err
    lines = _log(tmp_path / "study")
    [task_line] = [w for w in lines if w.startswith(TASK_LINE)]
    assert task_line.endswith("[x2]")  # one per speed task, counted on one line
    [glyph] = [w for w in lines if "Glyph 26085" in w]
    assert glyph.endswith("[x2]")  # two figures drawn (no tuning figure)
    assert list(result.warnings) == lines
    assert "study.json" in result.files


def test_pool_workers_warnings_come_back_as_lines_not_on_their_terminal(capfd):
    outputs = run_tasks(Capturing(warn_twice), range(4), Execution(workers=2))
    assert [o.result for o in outputs] == [0, 1, 2, 3]
    assert "overflow" not in capfd.readouterr().err  # the workers' stderr is this fd 2
    assert [o.warnings for o in outputs] == [
        (f"RuntimeWarning: overflow encountered in task {i % 2} (_tasks.py:{LINE}) [x2]",)
        for i in range(4)]
    merged = warning_lines([w for o in outputs for w in o.warnings])
    assert [line.rsplit(" ", 1)[1] for line in merged] == ["[x4]", "[x4]"]
