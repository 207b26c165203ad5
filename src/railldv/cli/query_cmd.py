"""``railldv query``: run SQL on the results database (read-only) and print the rows."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from railldv.cli._common import console


def _cell(value: object) -> str:
    if isinstance(value, float):
        return "NaN" if math.isnan(value) else f"{value:.6g}"
    return "" if value is None else str(value)


def _sql_and_db(args: list[str], db: Path | None, file: str | None) -> tuple[str, Path]:
    from railldv.errors import InvalidParameterError

    args = list(args)
    if db is None:
        if not args or (len(args) == 1 and file is None):
            raise InvalidParameterError("give the database: railldv query DB \"SQL\" "
                                        "(or --db DB)")
        db = Path(args.pop(0))
    if file is not None:
        if args:
            raise InvalidParameterError("give the SQL either as an argument or with --file, "
                                        "not both")
        return _read_sql(file), db
    if len(args) != 1:
        raise InvalidParameterError(
            "give one SQL statement: railldv query DB \"SELECT ...\"; SQL that starts with "
            "'-' goes after --: railldv query DB -- \"-- note\nSELECT 1\", or use --file")
    return args[0], db


def _read_sql(file: str) -> str:
    import sys

    from railldv.errors import InvalidParameterError

    if file == "-":
        return sys.stdin.read()
    try:
        return Path(file).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidParameterError(f"--file {file}: cannot read the SQL ({exc})") from None


def query(
    args: Annotated[list[str] | None, typer.Argument(
        help='[DB] SQL, e.g. results.duckdb "SELECT * FROM sleepers LIMIT 10" (DB may be '
             'given with --db instead). SQL starting with "-" goes after "--".',
        metavar="[DB] SQL")] = None,
    db: Annotated[Path | None, typer.Option("--db", help="DuckDB results database.")] = None,
    file: Annotated[str | None, typer.Option(
        "--file", "-f", help="Read the SQL from this file ('-': standard input).")] = None,
    csv: Annotated[
        Path | None, typer.Option("--csv", help="Also write every result row to this CSV.")
    ] = None,
    max_rows: Annotated[
        int, typer.Option("--max-rows", min=1, help="Rows to print (the CSV gets all).")
    ] = 50,
) -> None:
    """Run SQL on the results database (tables: recordings, sleepers); never writes to it.

    Only queries run (SELECT, WITH, DESCRIBE, SHOW, EXPLAIN), on a connection that reads
    no file but the database.
    """
    from railldv.fileio import atomic_path
    from railldv.results.store import query as run_query

    sql, db = _sql_and_db(args or [], db, file)
    frame = run_query(db, sql)
    table = Table(title=f"{len(frame)} row(s)")
    for col in frame.columns:
        numeric = frame[col].dtype.kind in "iuf"
        table.add_column(str(col), justify="right" if numeric else "left")
    for row in frame.head(max_rows).itertuples(index=False):
        table.add_row(*(_cell(v) for v in row))
    console.print(table)
    if len(frame) > max_rows:
        console.print(f"... {len(frame) - max_rows} more row(s); use --csv for all")
    if csv is not None:
        with atomic_path(csv) as tmp:
            frame.to_csv(tmp, index=False)
        console.print(f"wrote {csv}")
