"""``railldv query`` never writes and never reads outside the database; ``--db`` must be one."""

from __future__ import annotations

import hashlib
import subprocess
import sys

import pytest
from test_store import results, save

from railldv.errors import StoreError
from railldv.results import check_database_path, query, read_sleepers


def _snapshot(folder):
    return {p.relative_to(folder): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture
def stored(tmp_path):
    save(tmp_path, results())
    other = tmp_path / "elsewhere"
    other.mkdir()
    (other / "secret.csv").write_text("a,b\n1,2\n")
    return tmp_path / "results.duckdb"


WRITES = {
    "copy to another database": "COPY (SELECT 1 AS x) TO '{o}/railldv.duckdb' (FORMAT csv)",
    "copy table": "COPY sleepers TO '{o}/rows.csv'",
    "export database": "EXPORT DATABASE '{o}/dump'",
    "attach": "ATTACH '{o}/new.duckdb' AS other",
    "install": "INSTALL httpfs",
    "load": "LOAD httpfs",
    "create": "CREATE TABLE t AS SELECT 1",
    "insert": "INSERT INTO sleepers SELECT * FROM sleepers",
    "delete": "DELETE FROM sleepers",
    "pragma": "PRAGMA force_checkpoint",
    "checkpoint": "CHECKPOINT",
    "set": "SET enable_external_access = true",
    "select then copy": "SELECT 1; COPY sleepers TO '{o}/rows.csv'",
    "read an outside file": "SELECT * FROM read_csv('{o}/secret.csv')",
    "read an outside file, bare": "SELECT * FROM '{o}/secret.csv'",
    "write through a function": "SELECT * FROM read_text('{o}/secret.csv')",
}


@pytest.mark.parametrize("sql", WRITES.values(), ids=WRITES.keys())
def test_query_refuses_every_write_and_outside_read(stored, sql):
    folder = stored.parent
    before = _snapshot(folder)
    with pytest.raises(StoreError) as info:
        query(stored, sql.format(o=folder / "elsewhere"))
    assert "\n" not in str(info.value)
    assert _snapshot(folder) == before  # no file created or changed
    assert len(read_sleepers(stored)) == 40


def test_queries_still_answer(stored):
    assert query(stored, "WITH a AS (SELECT count(*) AS n FROM sleepers) SELECT n FROM a"
                 )["n"].iloc[0] == 40
    assert "sleepers" in set(query(stored, "SHOW TABLES")["name"])
    assert len(query(stored, "DESCRIBE sleepers")) >= 12
    assert query(stored, "-- a comment\nSELECT 1 AS one")["one"].iloc[0] == 1


def _cli(*args, stdin=None):
    return subprocess.run([sys.executable, "-m", "railldv", *args], capture_output=True,
                          text=True, timeout=120, input=stdin)


def test_cli_query_sql_starting_with_a_dash(stored):
    ok = _cli("query", str(stored), "--", "-- comment\nSELECT 41 + 1 AS answer")
    assert ok.returncode == 0, ok.stderr
    assert "42" in ok.stdout
    opt = _cli("query", "--db", str(stored), "--", "-- comment\nSELECT 43 AS answer")
    assert opt.returncode == 0, opt.stderr
    assert "43" in opt.stdout
    piped = _cli("query", str(stored), "--file", "-", stdin="-- c\nSELECT 44 AS answer\n")
    assert piped.returncode == 0, piped.stderr
    assert "44" in piped.stdout


def test_cli_copy_to_another_database_is_refused(stored):
    save(stored.parent / "elsewhere", results("rec-V"))
    victim = stored.parent / "elsewhere" / "results.duckdb"
    before = victim.read_bytes()
    proc = _cli("query", f"COPY (SELECT 1) TO '{victim}' (FORMAT csv)", "--db", str(stored))
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "read-only" in proc.stderr
    assert victim.read_bytes() == before


@pytest.mark.parametrize("make", ["csv", "dir", "memory", "empty"])
def test_db_must_be_a_duckdb_file_or_a_new_path(tmp_path, make):
    path = {"csv": tmp_path / "notdb.csv", "dir": tmp_path, "memory": ":memory:",
            "empty": tmp_path / "empty.duckdb"}[make]
    if make == "csv":
        path.write_text("a,b\n1,2\n")
    if make == "empty":
        path.write_bytes(b"")
    with pytest.raises(StoreError, match="--db"):
        check_database_path(path)
    assert check_database_path(tmp_path / "new.duckdb") == tmp_path / "new.duckdb"
    save(tmp_path, results())
    assert check_database_path(tmp_path / "results.duckdb").is_file()
