"""Process many recordings: one failure does not stop the others; finished ones are skipped.

Skipping (the default; ``force=True`` / ``railldv process --force`` reprocesses):
a recording is skipped when the results database already has its
``recordings`` row with

- the same run key: resolved configuration + processing options
  (:func:`railldv.recordings.options.run_config_toml`, column ``config_toml``),
- the same file fingerprint (:func:`recording_fingerprint`: recording id, file
  size and the file's processing history, so a re-imported or rewritten file is
  processed again), kept in the row's ``message`` JSON,
- status ``complete`` or ``partial`` (the run finished; ``partial`` only means some
  sleepers have no usable segment, which a re-run would not change),

and its ``sleepers.parquet`` is still in ``OUT/<recording_id>/``. The row is
written last, in one transaction with the sleeper rows, so a run killed
half-way leaves no row and the recording is processed again on the next run.
Reprocessing replaces the recording's rows in one transaction (one copy).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import h5py

from railldv.config import RailLdvConfig
from railldv.errors import RailLdvError, StoreError
from railldv.parallel import Execution
from railldv.recordings.options import ProcessOptions, resolve_options, run_config_toml
from railldv.recordings.outputs import recording_dir, write_outputs
from railldv.recordings.pipeline import (
    RecordingResult,
    block_tasks,
    combine_blocks,
    prepare_recording,
    resolve_config,
    run_blocks,
)

Status = Literal["processed", "skipped", "failed"]


@dataclass
class FileOutcome:
    """What happened to one file of a batch."""

    path: Path
    status: Status
    recording_id: str | None = None
    message: str = ""
    result: RecordingResult | None = None


def recording_fingerprint(path: str | os.PathLike) -> str | None:
    """SHA-256 of (recording id, file size, processing history); None if unreadable."""
    path = Path(path)
    try:
        size = path.stat().st_size
        with h5py.File(path, "r") as f:
            rec_id = f.attrs.get("recording_id", "")
            history = f.attrs.get("history_json", "")
    except OSError:
        return None
    text = json.dumps([_text(rec_id), size, _text(history)])
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _recording_id(path: Path) -> str | None:
    try:
        with h5py.File(path, "r") as f:
            value = f.attrs.get("recording_id")
    except OSError:
        return None
    return None if value is None else _text(value)


def already_done(db_path: Path, out_dir: Path, recording_id: str, run_toml: str,
                 fingerprint: str | None) -> bool:
    """True when the database holds a finished run of this file with this run key."""
    if fingerprint is None or not db_path.is_file():
        return False
    from railldv.store import query

    literal = recording_id.replace("'", "''")
    try:
        rows = query(db_path, "SELECT config_toml, status, message FROM recordings "
                              f"WHERE recording_id = '{literal}'")
    except StoreError:
        return False
    if rows.empty:
        return False
    row = rows.iloc[0]
    try:
        stored_fp = json.loads(row["message"] or "{}").get("fingerprint")
    except (ValueError, AttributeError):
        stored_fp = None
    return (row["config_toml"] == run_toml and row["status"] in ("complete", "partial")
            and stored_fp == fingerprint
            and (recording_dir(out_dir, recording_id) / "sleepers.parquet").is_file())


def _one_line(path: Path, exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    if not isinstance(exc, RailLdvError):
        text = f"internal error: {type(exc).__name__}: {text}"
    return text if text.startswith(str(path)) else f"{path}: {text}"


def process_one(path: Path, config: RailLdvConfig, options: ProcessOptions, *,
                out_dir: Path, db_path: Path | None, execution: Execution | None,
                progress: Callable[[int, int], None] | None = None) -> RecordingResult:
    """Process and write one recording, with block checkpoints (raises on failure)."""
    from railldv.recordings.checkpoint import (
        checkpointed,
        process_block_checkpointed,
        remove_checkpoints,
    )

    prep = prepare_recording(path, config, options)
    fingerprint = recording_fingerprint(path)
    tasks = block_tasks(prep, config, options)
    folder = recording_dir(out_dir, prep.recording_id) / ".blocks"
    if fingerprint is not None:
        wrapped = checkpointed(tasks, folder, run_config_toml(config, options), fingerprint)
        results = run_blocks(wrapped, execution, progress, fn=process_block_checkpointed)
    else:
        results = run_blocks(tasks, execution, progress)
    result = combine_blocks(prep, config, options, results)
    result.outputs = write_outputs(result, out_dir, db_path=db_path, fingerprint=fingerprint)
    remove_checkpoints(folder)
    return result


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
                       keep_results: bool = False) -> list[FileOutcome]:
    """Process each file into ``out_dir/<recording_id>/`` and the database.

    ``db_path`` defaults to ``out_dir/railldv.duckdb``. Every file gets a
    :class:`FileOutcome` (also passed to ``on_done`` as soon as it is known);
    failures are caught per file (the message is one line starting with the file
    name). ``keep_results`` keeps each
    :class:`RecordingResult` in its outcome (memory grows with the batch).
    """
    cfg = resolve_config(config)
    opts = resolve_options(options)
    out = Path(out_dir)
    db = out / "railldv.duckdb" if db_path is None else Path(db_path)
    run_toml = run_config_toml(cfg, opts)
    seen: dict[str, Path] = {}
    outcomes: list[FileOutcome] = []
    for raw in paths:
        outcome = _process_file(Path(raw), cfg, opts, out, db, run_toml, seen, execution,
                                force=force, on_start=on_start, progress=progress,
                                keep_results=keep_results)
        outcomes.append(outcome)
        if on_done is not None:
            on_done(outcome)
    return outcomes


def _process_file(path: Path, cfg: RailLdvConfig, opts: ProcessOptions, out: Path, db: Path,
                  run_toml: str, seen: dict[str, Path], execution: Execution | None, *,
                  force: bool, on_start: Callable[[Path], None] | None,
                  progress: Callable[[int, int], None] | None,
                  keep_results: bool) -> FileOutcome:
    if on_start is not None:
        on_start(path)
    rec_id = _recording_id(path) if path.is_file() else None
    if rec_id is not None and rec_id in seen:
        return FileOutcome(path, "failed", rec_id, f"{path}: recording_id {rec_id!r} was "
                           f"already processed from {seen[rec_id]} in this batch")
    if (not force and rec_id is not None
            and already_done(db, out, rec_id, run_toml, recording_fingerprint(path))):
        seen[rec_id] = path
        return FileOutcome(path, "skipped", rec_id, "already processed with this configuration")
    try:
        result = process_one(path, cfg, opts, out_dir=out, db_path=db, execution=execution,
                             progress=progress)
    except Exception as exc:  # one bad file must not stop the batch
        return FileOutcome(path, "failed", rec_id, _one_line(path, exc))
    seen[result.recording_id] = path
    return FileOutcome(path, "processed", result.recording_id,
                       result=result if keep_results else None, message=_summary(result))


def _summary(result: RecordingResult) -> str:
    frame = result.sleepers
    ok = int(frame["snr_db"].notna().sum())
    return (f"{len(frame)} sleepers ({ok} with a result), "
            f"{frame['speed_kmh'].min():.1f}-{frame['speed_kmh'].max():.1f} km/h, median SNR "
            f"{frame['snr_db'].median():.1f} dB -> {result.outputs.get('folder')}")
