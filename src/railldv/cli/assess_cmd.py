"""``railldv assess``: results of ``railldv process`` -> the sleepers to inspect."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from railldv.cli._common import console


def assess(
    folders: Annotated[list[Path], typer.Argument(
        help="Results folders of railldv process (each with railldv.duckdb): recordings "
             "of one line.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")],
    false_flag_rate: Annotated[float, typer.Option(
        "--false-flag-rate", help="Share of sound sleepers flagged by chance (alpha).")] = 0.01,
    neighbours: Annotated[int, typer.Option(
        "--neighbours", help="Sleepers on each side forming the neighbourhood.")] = 6,
    store: Annotated[bool, typer.Option(
        "--store/--no-store", help="Write the condition table into each folder's "
                                   "results database.")] = True,
) -> None:
    """Score every sleeper against its neighbours and the line; list the ones to inspect.

    Writes OUT/condition.csv and .parquet (one row per sleeper position: chainage_m,
    n_recordings, anomaly_score, flagged, reason, the features), condition_line.png,
    flagged_features.png and report.html (the sleepers to inspect first), and a
    condition table into each folder's railldv.duckdb.
    """
    from railldv.condition import ConditionSettings, assess_runs, load_store
    from railldv.errors import InvalidParameterError, StoreError
    from railldv.report.condition import write_condition

    try:
        settings = ConditionSettings(false_flag_rate=false_flag_rate, neighbours=neighbours)
    except ValueError as exc:
        from railldv.errors import format_validation_error

        raise InvalidParameterError(format_validation_error(exc, "invalid assess option")) \
            from None
    if out.exists() and not out.is_dir():
        raise StoreError(f"--out {out} is a file; give a folder (it is created if missing)")
    runs = []
    for folder in folders:
        runs.extend(load_store(folder))
    condition = assess_runs(runs, settings)
    files = write_condition(condition, out,
                            [f / "railldv.duckdb" for f in folders] if store else None)
    for note in condition.notes:
        console.print(f"note: {note}", highlight=False, soft_wrap=True)
    flagged = condition.flagged
    console.print(f"assess: {len(condition.table)} sleeper positions from "
                  f"{len(condition.recording_ids)} recording(s); {len(flagged)} to inspect",
                  highlight=False)
    for row in flagged.head(20).itertuples():
        console.print(f"  {row.chainage_m:10.2f} m  score {row.anomaly_score:5.1f}  "
                      f"{row.reason}", highlight=False, soft_wrap=True)
    console.print(f"report: {files['report']}", highlight=False)
