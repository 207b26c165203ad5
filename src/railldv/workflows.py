"""The whole jobs of the public API: compute, then write results, figures and reports.

Each is a thin composition of the floors below (see ``docs/architecture.md``): the
computation (:mod:`railldv.processing`, :mod:`railldv.studies`), the side effects on
disk (:mod:`railldv.runs`) and the presentation (:mod:`railldv.report`,
:mod:`railldv.viz`). The CLI commands ``process`` and ``study`` call these same
functions, so the API and the command line give the same files.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from railldv.config import RailLdvConfig
from railldv.parallel import Execution, Progress
from railldv.processing import pipeline
from railldv.processing.options import ProcessOptions, resolve_options
from railldv.report.recording import write_figures_and_report
from railldv.report.study import write_study
from railldv.runs import batch
from railldv.runs.warning_log import captured_warnings, warning_lines
from railldv.studies import StudyResult, StudySettings, compute_study

__all__ = ["process_recording", "process_recordings", "run_study"]


def process_recording(path: str | os.PathLike,
                      config: RailLdvConfig | str | os.PathLike | None = None, *,
                      out_dir: str | os.PathLike | None = None,
                      db_path: str | os.PathLike | None = None,
                      execution: Execution | None = None,
                      weighting: str | None = None,
                      options: ProcessOptions | dict[str, Any] | None = None,
                      progress: Progress | None = None) -> pipeline.RecordingResult:
    """Process one recording; with ``out_dir``, also write everything ``railldv process`` does.

    Without ``out_dir`` this is :func:`railldv.processing.process_recording` (nothing
    written). With it, results, figures, report, config and version go into
    ``out_dir/<recording_id>/`` (finished blocks checkpointed there, so an interrupted
    run resumes) and, with ``db_path``, the recording's rows into that DuckDB database.
    """
    if out_dir is None:
        return pipeline.process_recording(path, config, execution=execution,
                                          weighting=weighting, options=options,
                                          progress=progress)
    cfg = pipeline.resolve_config(config)
    opts = resolve_options(options, weighting=weighting)
    return batch.process_one(Path(path), cfg, opts, out_dir=Path(out_dir),
                             db_path=None if db_path is None else Path(db_path),
                             execution=execution, progress=progress,
                             extras=write_figures_and_report)


def process_recordings(paths: Sequence[str | os.PathLike],
                       config: RailLdvConfig | str | os.PathLike | None = None, *,
                       out_dir: str | os.PathLike,
                       db_path: str | os.PathLike | None = None,
                       execution: Execution | None = None,
                       options: ProcessOptions | dict[str, Any] | None = None,
                       force: bool = False,
                       figures: bool = True,
                       on_start: Callable[[Path], None] | None = None,
                       progress: Progress | None = None,
                       on_done: Callable[[batch.FileOutcome], None] | None = None,
                       keep_results: bool = False) -> list[batch.FileOutcome]:
    """``railldv process``: each file into ``out_dir/<recording_id>/`` and the database.

    ``figures=False`` writes the tables, metadata and database rows only (faster for
    long batches). Everything else is :func:`railldv.runs.batch.process_recordings`.
    """
    return batch.process_recordings(
        paths, config, out_dir=out_dir, db_path=db_path, execution=execution,
        options=options, force=force, on_start=on_start, progress=progress,
        on_done=on_done, keep_results=keep_results,
        extras=write_figures_and_report if figures else None)


def run_study(config: RailLdvConfig, settings: StudySettings, out_dir: str | os.PathLike,
              execution: Execution | None = None, *,
              progress: Progress | None = None) -> StudyResult:
    """Compute the study and write its tables, figures and report into ``out_dir``.

    Returns the :class:`~railldv.studies.StudyResult` with ``files`` naming what was
    written. Warnings (computing and drawing) go into ``study.json``, not the terminal.
    """
    with captured_warnings() as caught:
        result = compute_study(config, settings, execution, progress=progress)
        files = write_study(result, config, settings, out_dir, warnings=caught)
    return dataclasses.replace(result, files=files,
                               warnings=tuple(warning_lines([*result.warnings, *caught])))
