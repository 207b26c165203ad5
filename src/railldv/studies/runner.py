"""``compute_study``: the whole speed study, from configuration to its tables (no files).

Tasks (one per speed and seed) run through :mod:`railldv.parallel`; their rows
are gathered in task order and aggregated (:mod:`railldv.studies.analysis`).
Warnings raised while computing, in the tasks (in workers too) or the aggregation,
are recorded in ``StudyResult.warnings`` (:mod:`railldv.runs.warning_log`), not printed.
Writing the tables, figures and report is :func:`railldv.report.study.write_study`;
:func:`railldv.run_study` does both.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import pandas as pd

from railldv.config import RailLdvConfig
from railldv.parallel import Execution, Progress, run_tasks
from railldv.runs.warning_log import Capturing, captured_warnings, warning_lines
from railldv.studies import analysis
from railldv.studies.settings import StudySettings, middle_sleepers
from railldv.studies.tasks import SpeedTask, run_speed_task


@dataclass(frozen=True)
class StudyResult:
    """Tables and headline numbers of a study; ``files`` names what was written (if any),
    ``warnings`` what was warned while computing."""

    performance_rows: pd.DataFrame
    performance: pd.DataFrame
    tuning_rows: pd.DataFrame
    tuning: pd.DataFrame
    snr: pd.DataFrame
    snr_summary: pd.DataFrame
    paper_comparison: pd.DataFrame
    recommendation: analysis.Recommendation | None
    optimum: analysis.OptimalSpeed
    noise_linearity: analysis.LinearFit | None
    snr_extrema: analysis.SnrExtrema
    files: Mapping[str, Path] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()  # lines with counts (railldv.runs.warning_log)


def paper_table1() -> pd.DataFrame:
    """Table 1 of the paper (separation performance on simulations)."""
    text = resources.files("railldv.studies").joinpath("paper_table1.csv").read_text("utf-8")
    from io import StringIO

    return pd.read_csv(StringIO(text))


def build_tasks(config: RailLdvConfig, settings: StudySettings) -> list[SpeedTask]:
    """One task per (seed, speed); tuning sweeps at the tuning speeds of the first seed."""
    sleepers = tuple(middle_sleepers(config.track.n_sleepers, settings.n_sleepers))
    tuning_speeds = set(settings.resolved_tuning_speeds)
    tasks = []
    for k in range(settings.n_seeds):
        for speed in settings.speeds_kmh:
            tasks.append(SpeedTask(config=config, speed_kmh=speed, seed=settings.seed + k,
                                   sleepers=sleepers, settings=settings,
                                   tune=(k == 0 and speed in tuning_speeds)))
    return tasks


def compute_study(config: RailLdvConfig, settings: StudySettings,
                  execution: Execution | None = None, *,
                  progress: Progress | None = None) -> StudyResult:
    """Run all tasks and aggregate; writes nothing, prints no warning (see ``warnings``)."""
    with captured_warnings() as caught:
        result = _compute(config, settings, execution, progress, caught)
        return replace(result, warnings=tuple(warning_lines(caught)))


def _compute(config: RailLdvConfig, settings: StudySettings, execution: Execution | None,
             progress: Progress | None, caught: list) -> StudyResult:
    tasks = build_tasks(config, settings)
    captured = run_tasks(Capturing(run_speed_task), tasks, execution, progress=progress)
    outputs = []
    for output in captured:  # the tasks' own warnings, from wherever they ran
        caught.extend(output.warnings)
        outputs.append(output.result)
    perf_rows = pd.DataFrame([r for o in outputs for r in o["performance"]])
    tuning_rows = pd.DataFrame([r for o in outputs for r in o["tuning"]])
    snr = pd.DataFrame([r for o in outputs for r in o["snr"]])
    performance = analysis.performance_table(perf_rows)
    tuning = analysis.tuning_table(tuning_rows) if not tuning_rows.empty else tuning_rows
    recommendation = (
        analysis.recommend_setting(tuning, budget_factor=settings.cost_budget_factor)
        if not tuning.empty else None
    )
    summary = analysis.snr_summary(snr)
    speeds = summary["speed_kmh"].to_numpy()
    linearity = (analysis.linear_fit(speeds, summary["rms_noise_m_s_mean"].to_numpy())
                 if speeds.size >= 2 else None)
    return StudyResult(
        performance_rows=perf_rows,
        performance=performance,
        tuning_rows=tuning_rows,
        tuning=tuning,
        snr=snr,
        snr_summary=summary,
        paper_comparison=analysis.compare_with_paper(performance, paper_table1()),
        recommendation=recommendation,
        optimum=analysis.optimal_speed(snr, n_boot=settings.bootstrap_samples,
                                       seed=settings.seed),
        noise_linearity=linearity,
        snr_extrema=analysis.local_extrema(speeds, summary["snr_db_median"].to_numpy()),
    )
