"""Process many recordings: one failure does not stop the others; finished ones are skipped.

Skipping (the default; ``force=True`` / ``railldv process --force`` reprocesses):
a recording is skipped when the results database already has its
``recordings`` row with

- the same run key: resolved configuration + processing options
  (:func:`railldv.processing.options.run_config_toml`, column ``config_toml``),
- the same file fingerprint (:func:`recording_fingerprint`: recording id, file
  size and the file's processing history, so a re-imported or rewritten file is
  processed again), kept in the row's ``message`` JSON,
- status ``complete`` or ``partial`` (the run finished; ``partial`` only means some
  sleepers have no usable segment, which a re-run would not change),

and its ``sleepers.parquet`` is still in its folder (``OUT/<slug>-<hash>/``, or for a
store written before folders were unique, the old ``OUT/<recording_id>/``). The
folder is published together with the rows (:mod:`railldv.runs.publish`), so a run
killed half-way leaves neither and the recording is processed again on the next run.
Reprocessing replaces the recording's rows in one transaction (one copy).

Before anything is computed the batch checks ``--out`` and ``--db``, takes the
database's write lock (held until the batch ends), settles folders a killed run left
(:func:`railldv.runs.publish.recover`) and removes railldv's own temporary files older
than the run (:func:`railldv.fileio.clean_temporaries`). Warnings raised while a
recording is processed go into its ``processing.json`` (``warnings``), not the terminal.

Memory: unless the results are kept (``keep_results``), a recording's sleeper rows stream
to its staged table as the blocks arrive (:mod:`railldv.runs.stream`); the driver holds
no per-segment arrays or spectra.

Execution: one back-end (process pool or Dask client,
:func:`railldv.parallel.open_execution`) serves the whole batch. With a pool or
a cluster the block tasks of the next recording are submitted before the
current one is combined and written, so workers do not idle while the driver
writes figures; results are identical to a serial run. A worker that dies is
replaced and its unfinished blocks resubmitted (``Execution.retries``); finished
blocks are checkpointed, so a run killed at any point and started again with
the same arguments redoes only what was not finished.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from railldv.config import RailLdvConfig
from railldv.errors import RailLdvError, RecordingError, StoreError
from railldv.fileio import clean_temporaries, describe_os_error
from railldv.io.hdf5 import read_attrs
from railldv.parallel import Execution, Session, open_execution
from railldv.processing.options import ProcessOptions, resolve_options, run_config_toml
from railldv.processing.pipeline import (
    PreparedRecording,
    RecordingResult,
    block_combiner,
    block_tasks,
    combine_blocks,
    prepare_recording,
    resolve_config,
)
from railldv.results import ResultsDatabase, check_database_path
from railldv.runs.outputs import ExtraOutputs, legacy_recording_dir, recording_dir, write_outputs
from railldv.runs.publish import recover
from railldv.runs.replaced import replacement_note
from railldv.runs.stream import StreamedResult, write_streamed
from railldv.runs.warning_log import captured_warnings

Status = Literal["processed", "skipped", "failed"]


@dataclass(frozen=True)
class FileOutcome:
    """What happened to one file of a batch."""

    path: Path
    status: Status
    recording_id: str | None = None
    message: str = ""
    result: RecordingResult | None = None
    outputs: dict[str, Path] = field(default_factory=dict)


def recording_fingerprint(path: str | os.PathLike) -> str | None:
    """SHA-256 of (recording id, file size, processing history); None if unreadable."""
    path = Path(path)
    try:
        size = path.stat().st_size
        attrs = read_attrs(path)
    except (OSError, RecordingError):
        return None
    text = json.dumps([_text(attrs.get("recording_id", "")), size,
                       _text(attrs.get("history_json", ""))])
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _recording_id(path: Path) -> str | None:
    try:
        value = read_attrs(path).get("recording_id")
    except RecordingError:
        return None
    return None if value is None else _text(value)


def already_done(db: ResultsDatabase, out_dir: Path, recording_id: str, run_toml: str,
                 fingerprint: str | None) -> bool:
    """True when the database holds a finished run of this file with this run key."""
    if fingerprint is None:
        return False
    row = db.run_row(recording_id)
    if row is None:
        return False
    try:
        stored_fp = json.loads(row["message"] or "{}").get("fingerprint")
    except (ValueError, AttributeError):
        stored_fp = None
    # A store from before unique folders has no ``folder``: its run is in the old layout.
    folder = (out_dir / row["folder"] if row.get("folder")
              else legacy_recording_dir(out_dir, recording_id))
    return (row["config_toml"] == run_toml and row["status"] in ("complete", "partial")
            and stored_fp == fingerprint and (folder / "sleepers.parquet").is_file())


def _one_line(path: Path, exc: BaseException) -> str:
    if isinstance(exc, OSError) and not isinstance(exc, RailLdvError):
        text = describe_os_error(exc, exc.filename or path)
        return text if text.startswith(str(path)) else f"{path}: {text}"
    text = " ".join(str(exc).split()) or type(exc).__name__
    if not isinstance(exc, RailLdvError):
        text = f"internal error: {type(exc).__name__}: {text}"
    return text if text.startswith(str(path)) else f"{path}: {text}"


#: Recordings whose blocks are submitted ahead of the one being gathered (pool / Dask).
LOOKAHEAD = 1


@dataclass(eq=False)
class _Job:
    """One recording whose block tasks are submitted (or, serial, deferred)."""

    path: Path
    prep: PreparedRecording
    fingerprint: str | None
    fn: Callable[[Any], Any]
    tasks: list[Any]
    futures: list[Any]
    folder: Path
    caught: list[Any] = field(default_factory=list)
    previous: dict[str, Any] | None = None  # the stored recordings row this run replaces


def _submit(path: Path, config: RailLdvConfig, options: ProcessOptions, out_dir: Path,
            session: Session) -> _Job:
    """Steps 1-4 in the driver, then the block tasks (with checkpoints) to the session."""
    from railldv.processing.blocks import process_block
    from railldv.runs.checkpoint import checkpointed, process_block_checkpointed

    prep = prepare_recording(path, config, options)
    fingerprint = recording_fingerprint(path)
    tasks: list[Any] = block_tasks(prep, config, options)
    folder = recording_dir(out_dir, prep.recording_id) / ".blocks"
    fn: Callable[[Any], Any] = process_block
    if fingerprint is not None:
        tasks = checkpointed(tasks, folder, run_config_toml(config, options), fingerprint)
        fn = process_block_checkpointed
    return _Job(path, prep, fingerprint, fn, tasks, [session.submit(fn, t) for t in tasks],
                folder)


def _finish(job: _Job, config: RailLdvConfig, options: ProcessOptions, out_dir: Path,
            db: ResultsDatabase | None, session: Session,
            progress: Callable[[int, int], None] | None,
            extras: ExtraOutputs | None, *,
            keep: bool = True) -> tuple[RecordingResult | StreamedResult, dict[str, Path]]:
    """Gather the blocks, combine (step 6), write files, then the database rows.

    ``keep``: the whole :class:`RecordingResult` (memory grows with the sleepers); else
    the rows stream to the staged table as the blocks arrive (:mod:`railldv.runs.stream`).
    """
    from railldv.runs.checkpoint import block_warnings, remove_checkpoints

    total = sum(t.n_sleepers for t in job.tasks)

    def on_task(done: int, n_tasks: int) -> None:
        if progress is not None:
            progress(round(total * done / n_tasks), total)

    def gather(add: Callable[[Any], None]) -> None:
        session.gather(job.fn, job.tasks, job.futures, on_task,
                       on_result=lambda _, block: add(block))

    with captured_warnings() as caught:  # into processing.json, not the terminal
        caught[:0] = job.caught

        def all_warnings() -> list[Any]:
            caught[:0] = block_warnings(job.folder)  # those of the blocks, kept beside them
            return caught

        if keep:
            blocks = block_combiner(job.prep, options)  # filled as the blocks arrive
            gather(blocks.add)
            result: RecordingResult | StreamedResult = combine_blocks(job.prep, config,
                                                                      options, blocks)
            paths = write_outputs(result, out_dir, database=db, fingerprint=job.fingerprint,
                                  extras=extras, warnings=all_warnings())
        else:
            result, paths = write_streamed(job.prep, config, options, out_dir, gather,
                                           database=db, fingerprint=job.fingerprint,
                                           extras=extras, warnings=all_warnings)
    remove_checkpoints(job.folder)
    return result, paths


def process_one(path: Path, config: RailLdvConfig, options: ProcessOptions, *,
                out_dir: Path, db_path: Path | None, execution: Execution | None,
                progress: Callable[[int, int], None] | None = None,
                extras: ExtraOutputs | None = None) -> RecordingResult:
    """Process and write one recording, with block checkpoints (raises on failure)."""
    _check_out_dir(out_dir)
    db = None if db_path is None else ResultsDatabase(db_path)  # the lock before any work
    try:
        _tidy(out_dir, db)
        with open_execution(execution or Execution()) as live:
            job = _submit_quietly(path, config, options, out_dir, live.session)
            return _finish(job, config, options, out_dir, db, live.session, progress,
                           extras)[0]
    finally:
        if db is not None:
            db.close()


def _check_out_dir(out: Path) -> None:
    """``out`` is (or can become) a folder: refused with one line before any work."""
    if out.exists() and not out.is_dir():
        raise StoreError(f"--out {out} is a file; give a folder (it is created if missing)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StoreError(describe_os_error(exc, exc.filename or out)) from exc


def _tidy(out: Path, db: ResultsDatabase | None) -> None:
    """Settle what a killed run left in ``out`` (folders, railldv's temporary files)."""
    started = time.time()
    recover(out, None if db is None else db.run_row)
    clean_temporaries(out, older_than=started)


def _submit_quietly(path: Path, config: RailLdvConfig, options: ProcessOptions, out_dir: Path,
                    session: Session) -> _Job:
    """:func:`_submit` with its warnings kept for the recording's ``processing.json``."""
    with captured_warnings() as caught:
        job = _submit(path, config, options, out_dir, session)
    job.caught.extend(caught)
    return job


def process_recordings(paths: Sequence[str | os.PathLike],
                       config: RailLdvConfig | str | os.PathLike | None = None, *,
                       out_dir: str | os.PathLike,
                       db_path: str | os.PathLike | None = None,
                       execution: Execution | None = None,
                       options: ProcessOptions | dict[str, Any] | None = None,
                       force: bool = False,
                       on_start: Callable[[Path], None] | None = None,
                       progress: Callable[[int, int], None] | None = None,
                       on_done: Callable[[FileOutcome], None] | None = None,
                       keep_results: bool = False,
                       extras: ExtraOutputs | None = None) -> list[FileOutcome]:
    """Process each file into ``out_dir/<folder>/`` (:func:`recording_dir`) and the database.

    ``db_path`` defaults to ``out_dir/railldv.duckdb``. Every file gets a
    :class:`FileOutcome` (also passed to ``on_done`` as soon as it is known, in
    the order of ``paths``); failures are caught per file (the message is one
    line starting with the file name). One back-end serves the whole batch
    (see the module docstring). ``keep_results`` combines each recording in memory and
    keeps its :class:`RecordingResult` in its outcome (memory grows with the sleepers and
    the batch); without it the rows stream to the table (:mod:`railldv.runs.stream`). ``extras``
    writes more files per recording before its rows (the figures and report of
    :func:`railldv.workflows.process_recordings`); without it, tables, metadata and rows only.
    """
    cfg = resolve_config(config)
    opts = resolve_options(options)
    out = Path(out_dir)
    db_file = check_database_path(out / "railldv.duckdb" if db_path is None else db_path)
    _check_out_dir(out)
    run_toml = run_config_toml(cfg, opts)
    outcomes: list[FileOutcome] = []
    # The database's write lock is taken before any work and held for the batch.
    with ResultsDatabase(db_file) as db, open_execution(execution or Execution()) as live:
        _tidy(out, db)
        session = live.session
        lookahead = 0 if session.kind == "serial" else LOOKAHEAD
        batch = _Batch(cfg, opts, out, db, run_toml, session, force, on_start, progress,
                       keep_results, extras)
        queue: deque[FileOutcome | _Job] = deque()

        def emit() -> None:
            outcome = batch.finish(queue.popleft())
            outcomes.append(outcome)
            if on_done is not None:
                on_done(outcome)

        for raw in paths:
            path = Path(raw)
            rec_id = _recording_id(path) if path.is_file() else None
            while queue and rec_id is not None and rec_id in batch.in_flight:
                emit()  # the same id is still being processed: settle it first
            queue.append(batch.start(path, rec_id))
            while sum(isinstance(q, _Job) for q in queue) > lookahead:
                emit()
        while queue:
            emit()
    return outcomes


class _Batch:
    """State of one batch: what was done, what is in flight, how to start and finish."""

    def __init__(self, cfg: RailLdvConfig, opts: ProcessOptions, out: Path, db: ResultsDatabase,
                 run_toml: str, session: Session, force: bool,
                 on_start: Callable[[Path], None] | None,
                 progress: Callable[[int, int], None] | None, keep_results: bool,
                 extras: ExtraOutputs | None) -> None:
        self.cfg, self.opts, self.out, self.db, self.run_toml = cfg, opts, out, db, run_toml
        self.session, self.force, self.on_start = session, force, on_start
        self.progress, self.keep_results, self.extras = progress, keep_results, extras
        self.seen: dict[str, Path] = {}
        self.in_flight: dict[str, Path] = {}

    def start(self, path: Path, rec_id: str | None) -> FileOutcome | _Job:
        if rec_id is not None and rec_id in self.seen:
            return FileOutcome(path, "failed", rec_id, f"{path}: recording_id {rec_id!r} was "
                               f"already processed from {self.seen[rec_id]} in this batch")
        if (not self.force and rec_id is not None
                and already_done(self.db, self.out, rec_id, self.run_toml,
                                 recording_fingerprint(path))):
            self.seen[rec_id] = path
            return FileOutcome(path, "skipped", rec_id,
                               "already processed with this configuration")
        try:
            job = _submit_quietly(path, self.cfg, self.opts, self.out, self.session)
        except Exception as exc:  # one bad file must not stop the batch
            return FileOutcome(path, "failed", rec_id, _one_line(path, exc))
        job.previous = self.db.run_row(job.prep.recording_id)
        self.in_flight[job.prep.recording_id] = path
        return job

    def finish(self, item: FileOutcome | _Job) -> FileOutcome:
        if isinstance(item, FileOutcome):
            return item
        if self.on_start is not None:
            self.on_start(item.path)
        rec_id = item.prep.recording_id
        try:
            result, paths = _finish(item, self.cfg, self.opts, self.out, self.db,
                                    self.session, self.progress, self.extras,
                                    keep=self.keep_results)
        except Exception as exc:  # one bad file must not stop the batch
            return FileOutcome(item.path, "failed", rec_id, _one_line(item.path, exc))
        finally:
            self.in_flight.pop(rec_id, None)
        self.seen[rec_id] = item.path
        message = _summary(result, paths["folder"])
        if item.previous is not None:
            message += "; " + replacement_note(item.previous, self.run_toml, item.fingerprint)
        return FileOutcome(item.path, "processed", rec_id,
                           result=result if self.keep_results else None,
                           message=message, outputs=paths)


def _summary(result: RecordingResult | StreamedResult, folder: Path) -> str:
    from railldv.processing.summary import headline

    return f"{headline(result.sleepers).text()} -> {folder}"
