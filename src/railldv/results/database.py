"""The DuckDB results database: which paths are one, the write lock, the schema, the guard.

A results database is a DuckDB file or a path where none exists yet; anything else
(an existing CSV or other file, a folder, ``:memory:``) is refused before any work,
so rows are never "stored" where nobody can find them. :class:`ResultsDatabase`
holds the one write connection of a batch: opened (and the lock taken) before any
computing, it waits up to :data:`LOCK_TIMEOUT_S` for another process to let go and
then names that process. Queries run on a separate read-only connection that can
neither write nor read anything outside the database (:func:`read_only_connection`).
"""

from __future__ import annotations

import os
import re
import time
from pathlib import Path
from typing import Any

from railldv.errors import StoreError
from railldv.results.schema import SLEEPER_COLUMNS

#: Seconds a writer waits for another process to release the database.
LOCK_TIMEOUT_S = 10.0

_RECORDINGS_DDL = """
CREATE TABLE IF NOT EXISTS recordings (
    recording_id VARCHAR PRIMARY KEY, source_path VARCHAR, processed_utc TIMESTAMP,
    config_toml VARCHAR, railldv_version VARCHAR, status VARCHAR, n_sleepers INTEGER,
    n_sleepers_ok INTEGER, completion DOUBLE, message VARCHAR, folder VARCHAR)
"""
_SLEEPERS_DDL = (
    "CREATE TABLE IF NOT EXISTS sleepers ("
    + ", ".join(f"{k} {v}" for k, v in SLEEPER_COLUMNS.items())
    + ", PRIMARY KEY (recording_id, sleeper))"
)
# Stores written before the per-recording folder was recorded lack the column.
_MIGRATIONS = ("ALTER TABLE recordings ADD COLUMN IF NOT EXISTS folder VARCHAR",
               "ALTER TABLE sleepers ADD COLUMN IF NOT EXISTS passage_confidence DOUBLE")

_DUCKDB_MAGIC = b"DUCK"
_HELD_BY = re.compile(r"Conflicting lock is held in (.+?) \(PID (\d+)\)")


def check_database_path(path: str | os.PathLike) -> Path:
    """``path`` if it is a DuckDB file or does not exist yet; else :class:`StoreError`."""
    text = os.fspath(path)
    if not text.strip() or text.startswith(":"):
        raise StoreError(f"--db {text!r} is not a file path; give a .duckdb file, e.g. "
                         "--db results.duckdb (in-memory databases keep nothing)")
    db = Path(text)
    if db.is_dir():
        raise StoreError(f"--db {db} is a folder; give a database file inside it, e.g. "
                         f"--db {db / 'railldv.duckdb'}")
    if db.exists():
        try:
            with open(db, "rb") as f:
                head = f.read(12)
        except OSError as exc:
            raise StoreError(f"--db {db}: cannot read the file ({exc.strerror}); check "
                             "its permissions") from exc
        if head[8:12] != _DUCKDB_MAGIC:
            raise StoreError(f"--db {db} exists and is not a DuckDB database; give a "
                             "new path or an existing railldv.duckdb (nothing was changed)")
    return db


def _lock_message(db: Path, exc: Exception) -> str | None:
    text = str(exc)
    if "lock" not in text.lower():
        return None
    held = _HELD_BY.search(text)
    who = f"{held.group(1)} (PID {held.group(2)})" if held else "another process"
    return (f"{db}: the results database is in use by {who}; wait for it to finish "
            "(or close it) and run again, or use another --db")


def _connect_for_write(db: Path, timeout_s: float) -> Any:
    import duckdb

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return duckdb.connect(str(db), read_only=False)
        except duckdb.Error as exc:
            locked = _lock_message(db, exc)
            if locked is None:
                raise StoreError(f"{db}: cannot open the results database "
                                 f"({' '.join(str(exc).split())})") from exc
            if time.monotonic() >= deadline:
                raise StoreError(locked) from exc
            time.sleep(0.2)


class ResultsDatabase:
    """One write connection to the results database (schema created and migrated)."""

    def __init__(self, path: str | os.PathLike, *, timeout_s: float | None = None) -> None:
        import duckdb

        self.path = check_database_path(path)
        self.created = not self.path.exists()
        self.wrote = False
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(f"{self.path}: cannot create its folder ({exc.strerror})") \
                from exc
        self.con = _connect_for_write(
            self.path, LOCK_TIMEOUT_S if timeout_s is None else timeout_s)
        try:
            for sql in (_RECORDINGS_DDL, _SLEEPERS_DDL, *_MIGRATIONS):
                self.con.execute(sql)
        except duckdb.Error as exc:
            self.con.close()
            raise StoreError(f"{self.path}: not a railldv results database "
                             f"({' '.join(str(exc).split())})") from exc

    def run_row(self, recording_id: str) -> dict[str, Any] | None:
        """The ``recordings`` row of ``recording_id`` as a dict, or None."""
        cur = self.con.execute("SELECT * FROM recordings WHERE recording_id = ?",
                               [recording_id])
        names = [d[0] for d in cur.description]
        row = cur.fetchone()
        return None if row is None else dict(zip(names, row, strict=True))

    def close(self) -> None:
        """Close; a database this object created and never wrote to is removed again."""
        self.con.close()
        if self.created and not self.wrote:
            for leftover in (self.path, self.path.with_name(self.path.name + ".wal")):
                leftover.unlink(missing_ok=True)

    def __enter__(self) -> ResultsDatabase:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# Statement kinds a query may run; everything else (COPY, EXPORT, ATTACH, INSTALL, LOAD,
# PRAGMA, SET, CALL, CREATE, INSERT, ...) is refused before it runs.
_QUERY_TYPES = ("SELECT", "EXPLAIN")


def read_only_connection(db_path: str | os.PathLike) -> Any:
    """A read-only connection without access to any file but the database."""
    import duckdb

    path = Path(db_path)
    if not path.is_file():
        raise StoreError(f"{path}: no such results database")
    config = {"enable_external_access": False, "autoinstall_known_extensions": False,
              "autoload_known_extensions": False, "lock_configuration": True}
    try:
        return duckdb.connect(str(path), read_only=True, config=config)
    except duckdb.Error as exc:
        locked = _lock_message(path, exc)
        raise StoreError(locked or f"{path}: cannot open the results database "
                         f"({' '.join(str(exc).split())})") from exc


def check_query(sql: str) -> int:
    """Refuse statements that are not queries; return how many statements ``sql`` has."""
    import duckdb

    try:
        statements = duckdb.extract_statements(sql)
    except duckdb.Error as exc:
        raise StoreError("query failed: " + " ".join(str(exc).split())) from exc
    for statement in statements:
        kind = statement.type.name
        if kind not in _QUERY_TYPES:
            raise StoreError(f"query refused: {kind} statements are not allowed; railldv "
                             "query is read-only (SELECT, WITH, DESCRIBE, SHOW, EXPLAIN); "
                             "use --csv to save rows")
    return len(statements)
