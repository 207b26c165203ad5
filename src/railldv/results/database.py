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
from railldv.results.schema import (
    ADDED_COLUMNS,
    RESULTS_SCHEMA_VERSION,
    SLEEPER_COLUMNS,
    renames_since,
)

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
               *(f"ALTER TABLE sleepers ADD COLUMN IF NOT EXISTS {c} {SLEEPER_COLUMNS[c]}"
                 for c in ADDED_COLUMNS))
_SCHEMA_DDL = "CREATE TABLE IF NOT EXISTS railldv_schema (version INTEGER NOT NULL)"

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
            self.migrated_from = migrate(self.con)
            for sql in (_RECORDINGS_DDL, _SLEEPERS_DDL, *_MIGRATIONS):
                self.con.execute(sql)
        except duckdb.Error as exc:
            self.con.close()
            raise StoreError(f"{self.path}: not a railldv results database "
                             f"({' '.join(str(exc).split())})") from exc
        if self.migrated_from is not None:
            self.wrote = True  # a migrated store is kept even if nothing else is written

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


def stored_version(con: Any) -> int | None:
    """The results-schema version of the database on ``con``: its ``railldv_schema`` row;
    1 for a store of railldv 0.1 (tables, no version); None for an empty database."""
    tables = {row[0] for row in con.execute(
        "SELECT table_name FROM information_schema.tables WHERE table_schema = 'main'"
    ).fetchall()}
    if "railldv_schema" in tables:
        row = con.execute("SELECT max(version) FROM railldv_schema").fetchone()
        return int(row[0]) if row and row[0] is not None else 1
    return 1 if "sleepers" in tables else None


def migrate(con: Any) -> int | None:
    """Bring the database on ``con`` to :data:`RESULTS_SCHEMA_VERSION` in one transaction.

    Columns are renamed by :data:`~railldv.results.schema.COLUMN_RENAMES` (the rows are kept);
    returns the version migrated from, or None when nothing had to change. A store of a newer
    railldv is refused: its columns are not known here.
    """
    version = stored_version(con)
    if version is not None and version > RESULTS_SCHEMA_VERSION:
        raise StoreError(f"the results database has schema version {version}, newer than this "
                         f"railldv's {RESULTS_SCHEMA_VERSION}; upgrade railldv to open it")
    if version == RESULTS_SCHEMA_VERSION:
        return None
    con.execute("BEGIN TRANSACTION")
    try:
        if version is not None:
            present = {row[0] for row in con.execute(
                "SELECT column_name FROM information_schema.columns "
                "WHERE table_name = 'sleepers'").fetchall()}
            for old, new in renames_since(version).items():
                if old in present:
                    con.execute(f'ALTER TABLE sleepers RENAME COLUMN "{old}" TO "{new}"')
        con.execute(_SCHEMA_DDL)
        con.execute("DELETE FROM railldv_schema")
        con.execute("INSERT INTO railldv_schema VALUES (?)", [RESULTS_SCHEMA_VERSION])
        con.execute("COMMIT")
    except BaseException:
        con.execute("ROLLBACK")
        raise
    return version


def _migrate_for_reading(path: Path) -> None:
    """Migrate an older store before a read-only connection opens it (a query must see the
    current columns); a store that cannot be opened for writing says how to fix it."""
    import duckdb

    try:
        con = duckdb.connect(str(path), read_only=True)
    except duckdb.Error:
        return  # the read-only open below reports it
    try:
        version = stored_version(con)
    finally:
        con.close()
    if version is None or version == RESULTS_SCHEMA_VERSION:
        return
    try:
        ResultsDatabase(path).close()
    except StoreError as exc:
        raise StoreError(f"{path}: written by an older railldv (results schema {version}); "
                         f"it is migrated to schema {RESULTS_SCHEMA_VERSION} when opened for "
                         f"writing, which failed: {exc}") from exc


# Statement kinds a query may run; everything else (COPY, EXPORT, ATTACH, INSTALL, LOAD,
# PRAGMA, SET, CALL, CREATE, INSERT, ...) is refused before it runs.
_QUERY_TYPES = ("SELECT", "EXPLAIN")


def read_only_connection(db_path: str | os.PathLike) -> Any:
    """A read-only connection without access to any file but the database."""
    import duckdb

    path = Path(db_path)
    if not path.is_file():
        raise StoreError(f"{path}: no such results database")
    _migrate_for_reading(path)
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
