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


def query(
    sql: Annotated[str, typer.Argument(help='SQL, e.g. "SELECT * FROM sleepers LIMIT 10".')],
    db: Annotated[Path, typer.Option("--db", help="DuckDB results database.")],
    csv: Annotated[
        Path | None, typer.Option("--csv", help="Also write every result row to this CSV.")
    ] = None,
    max_rows: Annotated[
        int, typer.Option("--max-rows", min=1, help="Rows to print (the CSV gets all).")
    ] = 50,
) -> None:
    """Run SQL on the results database (tables: recordings, sleepers); never writes to it."""
    from railldv.fileio import atomic_path
    from railldv.results.store import query as run_query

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
