"""Per-sleeper results: the schema (columns, units, quality flags) and the DuckDB store."""

from railldv.results.chainage import join_by_chainage, join_runs
from railldv.results.database import ResultsDatabase, check_database_path
from railldv.results.schema import (
    SLEEPER_COLUMNS,
    QualityFlag,
    check_sleeper_table,
    flag_names,
    sleeper_table,
)
from railldv.results.store import (
    RunInfo,
    query,
    read_sleepers,
    run_info,
    store_results,
    store_rows,
    write_sleeper_files,
)

__all__ = [
    "SLEEPER_COLUMNS",
    "QualityFlag",
    "ResultsDatabase",
    "RunInfo",
    "check_database_path",
    "check_sleeper_table",
    "flag_names",
    "join_by_chainage",
    "join_runs",
    "query",
    "read_sleepers",
    "run_info",
    "sleeper_table",
    "store_results",
    "store_rows",
    "write_sleeper_files",
]
