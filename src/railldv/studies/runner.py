"""``run_study``: the whole speed study, from configuration to report.

Tasks (one per speed and seed) run through :mod:`railldv.parallel`; their rows
are gathered in task order, aggregated (:mod:`railldv.studies.analysis`) and
written with figures and an HTML report. Everything is written into a staging
folder first and moved into the output folder only when complete, report last,
so a failed run never leaves a partial report that looks complete.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import pandas as pd

from railldv.config import RailLdvConfig
from railldv.errors import StoreError
from railldv.parallel import Execution, Progress, run_tasks
from railldv.provenance import package_version
from railldv.studies import analysis
from railldv.studies.settings import StudySettings, middle_sleepers
from railldv.studies.tasks import SpeedTask, run_speed_task


@dataclass
class StudyResult:
    """Tables and headline numbers of a study (and where they were written)."""

    performance_rows: pd.DataFrame
    performance: pd.DataFrame
    tuning_rows: pd.DataFrame
    tuning: pd.DataFrame
    snr: pd.DataFrame
    snr_summary: pd.DataFrame
    paper_comparison: pd.DataFrame
    recommendation: dict[str, float] | None
    optimum: dict[str, float]
    noise_linearity: dict[str, float]
    snr_extrema: dict[str, list[float]]
    files: dict[str, Path] = field(default_factory=dict)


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
    """Run all tasks and aggregate; writes nothing."""
    tasks = build_tasks(config, settings)
    outputs = run_tasks(run_speed_task, tasks, execution, progress=progress)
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
    linearity = (analysis.linear_fit(speeds, summary["rms_noise_mean"].to_numpy())
                 if speeds.size >= 2 else {})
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


def _write_table(frame: pd.DataFrame, stage: Path, stem: str, meta: dict[str, str]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    frame.to_csv(stage / f"{stem}.csv", index=False)
    arrow = pa.Table.from_pandas(frame, preserve_index=False)
    arrow = arrow.replace_schema_metadata({**(arrow.schema.metadata or {}),
                                           **{k.encode(): v.encode() for k, v in meta.items()}})
    pq.write_table(arrow, stage / f"{stem}.parquet")


def write_study(result: StudyResult, config: RailLdvConfig, settings: StudySettings,
                out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write tables (CSV + Parquet), figures, config.toml and report.html into ``out_dir``."""
    from railldv import plots
    from railldv.studies.report import build_report

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StoreError(f"cannot create output folder {out}: {exc.strerror}") from None
    stage = Path(tempfile.mkdtemp(prefix=".study-", dir=out))
    try:
        meta = {"railldv_version": package_version(), "config_toml": config.to_toml(),
                "study_settings": settings.model_dump_json()}
        _write_table(result.performance, stage, "separation_performance", meta)
        _write_table(result.performance_rows, stage, "separation_per_sleeper", meta)
        if not result.tuning.empty:
            _write_table(result.tuning, stage, "tuning", meta)
            plots.plot_tuning(result.tuning, stage / "tuning.png")
        snr_cols = ["speed_kmh", "sleeper", "rms_vibration_full", "rms_vibration_ldv",
                    "rms_noise", "snr_db", "snr_db_estimated", "seed", "n_samples"]
        _write_table(result.snr[snr_cols], stage, "snr_vs_speed", meta)
        _write_table(result.paper_comparison, stage, "table1_comparison", meta)
        plots.plot_performance(result.performance, paper_table1(), stage / "table1.png")
        plots.plot_speed_characteristics(result.snr, stage / "snr_vs_speed.png",
                                         result.optimum)
        (stage / "config.toml").write_text(
            f"# railldv {package_version()}: resolved configuration of this study\n"
            + config.to_toml(), encoding="utf-8")
        (stage / "study_settings.json").write_text(settings.model_dump_json(indent=2))
        build_report(result, config, settings).write(stage / "report.html",
                                                     config_toml=config.to_toml())
        files = {}
        names = sorted(p.name for p in stage.iterdir())
        names.remove("report.html")
        for name in [*names, "report.html"]:  # the report last: present only when complete
            os.replace(stage / name, out / name)
            files[name] = out / name
        return files
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def run_study(config: RailLdvConfig, settings: StudySettings, out_dir: str | os.PathLike,
              execution: Execution | None = None, *,
              progress: Progress | None = None) -> StudyResult:
    """Compute the study and write everything into ``out_dir``."""
    result = compute_study(config, settings, execution, progress=progress)
    result.files = write_study(result, config, settings, out_dir)
    return result
