"""``railldv query``: run SQL on the results database (read-only) and print the rows."""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from railldv.cli._common import console

FORMATS = ("table", "csv", "markdown", "json")


def _cell(value: object) -> str:
    if isinstance(value, float):
        return "NaN" if math.isnan(value) else f"{value:.6g}"
    return "" if value is None else str(value)


def _table_console() -> Console:
    """A console as wide as the terminal is now (COLUMNS first): the shared console fixed
    its width when it was created, perhaps in another environment."""
    return Console(markup=False, width=shutil.get_terminal_size((console.width, 24)).columns)


def _natural_width(frame) -> int:
    widths = [max([len(str(c)), *(max(map(len, _cell(v).splitlines() or [""]))
                                  for v in frame[c])]) for c in frame.columns]
    return sum(widths) + 3 * len(widths) + 1


def _print_records(frame, title: str, out: Console) -> None:
    """One two-column block per row (column, value): a row too wide for the terminal stays
    readable, each value on its own line, wrapped only when longer than the terminal."""
    out.print(title)
    for number, row in enumerate(frame.itertuples(index=False), 1):
        table = Table(title=f"row {number}", show_header=False, title_justify="left")
        table.add_column("column", style="bold", no_wrap=True)
        table.add_column("value", overflow="fold")
        for col, value in zip(frame.columns, row, strict=True):
            table.add_row(str(col), _cell(value))
        out.print(table)


def _print_table(frame, title: str) -> None:
    out = _table_console()
    if len(frame.columns) > 1 and _natural_width(frame) > out.width:
        _print_records(frame, title, out)
        return
    table = Table(title=title)
    for col in frame.columns:
        numeric = frame[col].dtype.kind in "iuf"
        # fold: long values (paths, configurations) wrap onto more lines instead of being cut
        table.add_column(str(col), justify="right" if numeric else "left", overflow="fold")
    for row in frame.itertuples(index=False):
        table.add_row(*(_cell(v) for v in row))
    out.print(table)


def _markdown(frame) -> str:
    def cell(value: object) -> str:
        return _cell(value).replace("|", "\\|").replace("\n", "<br>")

    lines = ["| " + " | ".join(cell(c) for c in frame.columns) + " |",
             "| " + " | ".join("---:" if frame[c].dtype.kind in "iuf" else "---"
                               for c in frame.columns) + " |"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |"
              for row in frame.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def render_rows(frame, fmt: str) -> str:
    """``frame`` as csv, markdown or json text (every value whole, nothing cut)."""
    if fmt == "csv":
        return frame.to_csv(index=False)
    if fmt == "markdown":
        return _markdown(frame)
    return frame.to_json(orient="records", date_format="iso", indent=1) + "\n"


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
    fmt: Annotated[str, typer.Option(
        "--format", help="table (long values wrapped), csv, markdown or json: every value "
                         "printed whole.")] = "table",
) -> None:
    """Run SQL on the results database (tables: recordings, sleepers); never writes to it.

    Only queries run (SELECT, WITH, DESCRIBE, SHOW, EXPLAIN), on a connection that reads
    no file but the database.
    """
    from railldv.cli._common import err_console
    from railldv.errors import InvalidParameterError
    from railldv.fileio import atomic_path
    from railldv.results.store import query as run_query

    if fmt not in FORMATS:
        raise InvalidParameterError(f"--format {fmt!r}: choose one of {', '.join(FORMATS)}")
    sql, db = _sql_and_db(args or [], db, file)
    frame = run_query(db, sql)
    more = len(frame) - max_rows
    if fmt == "table":
        _print_table(frame.head(max_rows), f"{len(frame)} row(s)")
    else:
        import sys

        sys.stdout.write(render_rows(frame.head(max_rows), fmt))
        sys.stdout.flush()
    if more > 0:
        # machine formats keep standard output parseable: the note goes to standard error
        note = console if fmt == "table" else err_console
        note.print(f"... {more} more row(s); raise --max-rows or use --csv for all")
    if csv is not None:
        with atomic_path(csv) as tmp:
            frame.to_csv(tmp, index=False)
        console.print(f"wrote {csv}")
