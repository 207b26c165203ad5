"""``railldv bench``: throughput and ratio to a baseline measured in the same run."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from railldv.cli._common import console


def _fmt(value: float | None) -> str:
    if value is None:
        return "-"
    if value >= 100:
        return f"{value:,.0f}"
    return f"{value:.3g}"


def bench(
    suites: Annotated[
        list[str] | None, typer.Argument(help="Suites to run (default: all).")
    ] = None,
    quick: Annotated[bool, typer.Option("--quick", help="Smaller problem sizes.")] = False,
    csv: Annotated[
        Path | None, typer.Option("--csv", help="Also write the rows to this CSV file.")
    ] = None,
) -> None:
    """Time railldv's kernels against straightforward baselines, in the same run."""
    from threadpoolctl import threadpool_limits

    from railldv.bench import run_suites

    # One core: BLAS threads would otherwise make the comparison machine-dependent.
    with threadpool_limits(limits=1):
        rows = run_suites(suites, quick=quick)
    table = Table(title="railldv bench (one core unless noted)")
    for col in ("suite", "case", "throughput", "unit", "baseline", "ratio", "notes"):
        numeric = col in {"throughput", "baseline", "ratio"}
        table.add_column(col, justify="right" if numeric else "left")
    for row in rows:
        ratio = row.ratio
        table.add_row(
            row.suite,
            row.name,
            _fmt(row.throughput),
            row.unit,
            f"{_fmt(row.baseline)} ({row.baseline_name})" if row.baseline is not None else "-",
            f"{ratio:,.1f}x" if ratio is not None else "-",
            row.notes,
        )
    console.print(table)
    if csv is not None:
        import pandas as pd

        from railldv.fileio import atomic_path

        frame = pd.DataFrame(
            [
                {
                    "suite": r.suite,
                    "case": r.name,
                    "throughput": r.throughput,
                    "unit": r.unit,
                    "baseline": r.baseline,
                    "baseline_name": r.baseline_name,
                    "ratio": r.ratio,
                    "seconds": r.seconds,
                    "notes": r.notes,
                    **r.extra,
                }
                for r in rows
            ]
        )
        with atomic_path(csv) as tmp:
            frame.to_csv(tmp, index=False)
