"""Per-sleeper results: files beside each run and a DuckDB catalogue of all runs.

One processed recording gives one row per sleeper (:data:`SLEEPER_COLUMNS`),
written as ``sleepers.parquet`` and ``sleepers.csv`` (atomic) with ``run.json``
(configuration, version) beside them, and into a DuckDB database with two
tables:

``recordings``
    one row per recording: ``recording_id`` (key), ``source_path``,
    ``processed_utc``, ``config_toml``, ``railldv_version``, ``status``
    (``complete``: every sleeper has a result; ``partial``: some have none),
    ``n_sleepers``, ``n_sleepers_ok``, ``completion`` (= ok / total), ``message``.
``sleepers``
    the rows of every recording, keyed by (``recording_id``, ``sleeper``).

Reprocessing a recording replaces its recording row and all its sleeper rows
in one transaction: a failure or a killed process at any point leaves the
previous rows exactly as they were.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from railldv.errors import StoreError
from railldv.fileio import write_table, write_text_atomic
from railldv.provenance import package_version
from railldv.results.database import ResultsDatabase, check_query, read_only_connection
from railldv.results.schema import (
    RESULTS_SCHEMA_VERSION,
    SLEEPER_COLUMNS,
    QualityFlag,
    check_sleeper_table,
)


@dataclass(frozen=True)
class RunInfo:
    """The ``recordings`` row of one processed recording."""

    recording_id: str
    source_path: str
    processed_utc: str
    config_toml: str
    railldv_version: str
    status: str
    n_sleepers: int
    n_sleepers_ok: int
    completion: float
    message: str = ""
    folder: str = ""


def run_info(frame: pd.DataFrame, *, source_path: str | os.PathLike, config_toml: str,
             message: str = "", folder: str = "") -> RunInfo:
    """The recording row for ``frame``: status from how many sleepers have a result."""
    ok = int((~(frame["flags"].to_numpy() & QualityFlag.NO_RESULT).astype(bool)).sum())
    total = len(frame)
    return counted_run_info(str(frame["recording_id"].iloc[0]) if total else "", total, ok,
                            source_path=source_path, config_toml=config_toml,
                            message=message, folder=folder)


def counted_run_info(recording_id: str, n_sleepers: int, n_sleepers_ok: int, *,
                     source_path: str | os.PathLike, config_toml: str, message: str = "",
                     folder: str = "") -> RunInfo:
    """The recording row of ``n_sleepers`` rows of which ``n_sleepers_ok`` have a result."""
    total, ok = int(n_sleepers), int(n_sleepers_ok)
    return RunInfo(
        recording_id=recording_id,
        source_path=str(source_path),
        processed_utc=_dt.datetime.now(_dt.UTC).replace(tzinfo=None).isoformat(
            timespec="seconds"),
        config_toml=config_toml, railldv_version=package_version(),
        status="complete" if ok == total else "partial",
        n_sleepers=total, n_sleepers_ok=ok, completion=ok / total if total else 0.0,
        message=message, folder=folder,
    )


def write_sleeper_files(out_dir: str | os.PathLike, frame: pd.DataFrame,
                        run: RunInfo) -> dict[str, Path]:
    """Write ``sleepers.parquet``, ``sleepers.csv`` and ``run.json`` into ``out_dir``."""
    frame = check_sleeper_table(frame)
    out = Path(out_dir)
    paths = write_table(frame, out, "sleepers", {
        "railldv_run": json.dumps(asdict(run)),
        "railldv_results_schema": str(RESULTS_SCHEMA_VERSION)})
    paths["run"] = write_run_json(out, run)
    return paths


def write_run_json(out_dir: str | os.PathLike, run: RunInfo) -> Path:
    """``run.json`` (the recording row: configuration, version, counts) in ``out_dir``."""
    out = Path(out_dir)
    try:
        return write_text_atomic(out / "run.json", json.dumps(asdict(run), indent=2) + "\n")
    except OSError as exc:
        raise StoreError(f"{out}: cannot write result files ({exc})") from exc


def _delete_rows(con: Any, recording_id: str) -> None:
    con.execute("DELETE FROM sleepers WHERE recording_id = ?", [recording_id])
    con.execute("DELETE FROM recordings WHERE recording_id = ?", [recording_id])


def _insert_run(con: Any, run: RunInfo) -> None:
    row = asdict(run)
    con.execute(f"INSERT INTO recordings ({', '.join(row)}) VALUES "
                f"({', '.join('?' for _ in row)})", list(row.values()))


def _insert_rows(con: Any, frame: pd.DataFrame, run: RunInfo) -> None:
    _insert_run(con, run)
    con.register("_railldv_new_rows", frame)
    try:
        cols = ", ".join(SLEEPER_COLUMNS)
        con.execute(f"INSERT INTO sleepers ({cols}) SELECT {cols} FROM _railldv_new_rows")
    finally:
        con.unregister("_railldv_new_rows")


def _insert_table(con: Any, parquet: Path, run: RunInfo) -> None:
    _insert_run(con, run)
    cols = ", ".join(SLEEPER_COLUMNS)
    # DuckDB reads the file in row groups: the rows are never all in this process at once.
    con.execute(f"INSERT INTO sleepers ({cols}) SELECT {cols} FROM read_parquet(?)",
                [str(parquet)])


def store_rows(db: ResultsDatabase, frame: pd.DataFrame, run: RunInfo,
               before_commit: Callable[[], None] | None = None) -> None:
    """Replace the rows of ``run.recording_id`` in ``db`` in one transaction.

    ``before_commit`` runs inside the transaction after the new rows are inserted
    (the per-recording folder is published there); if it raises, the transaction
    rolls back and the exception propagates.
    """
    frame = check_sleeper_table(frame)
    if str(frame["recording_id"].iloc[0]) != run.recording_id:
        raise StoreError("results table and run info name different recordings")
    _replace(db, run, lambda con: _insert_rows(con, frame, run), before_commit)


def store_table(db: ResultsDatabase, parquet: str | os.PathLike, run: RunInfo,
                before_commit: Callable[[], None] | None = None) -> None:
    """:func:`store_rows` from a ``sleepers.parquet`` written by :func:`write_sleeper_files`
    or a :class:`SleeperTableWriter` (its rows must all be ``run.recording_id``'s)."""
    path = Path(parquet)

    def insert(con: Any) -> None:
        _insert_table(con, path, run)
        found = con.execute("SELECT count(*), count(DISTINCT recording_id), "
                            "min(recording_id) FROM read_parquet(?)", [str(path)]).fetchone()
        if found[0] != run.n_sleepers or found[1] != 1 or found[2] != run.recording_id:
            raise StoreError(f"{path}: the table does not hold the {run.n_sleepers} rows "
                             f"of {run.recording_id!r}")

    _replace(db, run, insert, before_commit)


def _replace(db: ResultsDatabase, run: RunInfo, insert: Callable[[Any], None],
             before_commit: Callable[[], None] | None) -> None:
    import duckdb

    con = db.con
    try:
        con.execute("BEGIN TRANSACTION")
        try:
            _delete_rows(con, run.recording_id)
            insert(con)
            if before_commit is not None:
                before_commit()
            con.execute("COMMIT")
            db.wrote = True
        except BaseException:
            with contextlib.suppress(duckdb.Error):
                con.execute("ROLLBACK")
            raise
    except duckdb.Error as exc:
        raise StoreError(f"{db.path}: cannot store results of {run.recording_id!r} "
                         f"({' '.join(str(exc).split())}); the previous rows are kept") \
            from exc


def store_results(db_path: str | os.PathLike, frame: pd.DataFrame, run: RunInfo) -> None:
    """Replace the rows of ``run.recording_id`` in the database, in one transaction.

    Raises
    ------
    StoreError
        The database cannot be opened (not a DuckDB file, missing folder rights,
        locked by another process) or the write failed; the previous rows are then
        unchanged.
    """
    with ResultsDatabase(db_path) as db:
        store_rows(db, frame, run)


def query(db_path: str | os.PathLike, sql: str) -> pd.DataFrame:
    """Run ``sql`` on a read-only connection and return the result of its last statement.

    Only queries run (SELECT, WITH, DESCRIBE, SHOW, EXPLAIN), on a connection that can
    read no file but the database: nothing is written, nothing outside is read.

    Raises
    ------
    StoreError
        Missing database, SQL error, or a statement that is not a query.
    """
    import duckdb

    if not isinstance(sql, str) or not sql.strip():
        raise StoreError("query failed: the SQL statement is empty")
    if check_query(sql) == 0:
        raise StoreError("query failed: the statement returns no rows (comments only, "
                         "or not a query)")
    con = read_only_connection(db_path)
    try:
        result = con.execute(sql)
        if result is None or result.description is None:
            raise StoreError("query failed: the statement returns no rows (not a query)")
        return result.fetchdf()
    except duckdb.Error as exc:
        # DuckDB's messages span lines (caret diagrams): one line for the CLI.
        raise StoreError("query failed: " + " ".join(str(exc).split())) from exc
    finally:
        con.close()


def read_sleepers(db_path: str | os.PathLike, recording_id: str | None = None) -> pd.DataFrame:
    """The sleepers table (of one recording if given), ordered by recording and sleeper."""
    sql = "SELECT * FROM sleepers"
    if recording_id is not None:
        sql += " WHERE recording_id = " + "'" + recording_id.replace("'", "''") + "'"
    return query(db_path, sql + " ORDER BY recording_id, sleeper")


def store_condition(db_path: str | os.PathLike, frame: pd.DataFrame) -> None:
    """Replace the ``condition`` table of the database by ``frame`` (one transaction).

    The table of the last ``railldv assess`` that used this database: one row per sleeper
    position of the assessed line.
    """
    import duckdb

    with ResultsDatabase(db_path) as db:
        con = db.con
        try:
            con.execute("BEGIN TRANSACTION")
            con.register("_railldv_condition", frame)
            try:
                con.execute("CREATE OR REPLACE TABLE condition AS "
                            "SELECT * FROM _railldv_condition")
            finally:
                con.unregister("_railldv_condition")
            con.execute("COMMIT")
            db.wrote = True
        except duckdb.Error as exc:
            with contextlib.suppress(duckdb.Error):
                con.execute("ROLLBACK")
            raise StoreError(f"{db.path}: cannot store the condition table "
                             f"({' '.join(str(exc).split())}); the previous one is kept") \
                from exc
