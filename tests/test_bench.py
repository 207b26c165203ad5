"""``railldv bench --quick`` as a smoke test: every suite gives well-formed rows.

Numbers are checked to be finite and positive, never their size: no timing assertions
(the machine is shared). The scale suite runs on a 5 s recording
(``RAILLDV_BENCH_SCALE_S``, the smallest setting the code allows besides ``--quick``).
"""

from __future__ import annotations

import importlib
import math
import os
import time

import pandas as pd
import pytest
from typer.testing import CliRunner

from railldv.bench import SUITES, BenchRow, run_suites

# quick runs of 10-30 s on two shared cores (numba kernels compiled)
SLOW = {"study", "dynamics"}
# quick runs of 35-65 s (recordings: 120 sleepers, not configurable; scale: two
# subprocesses that compile their own kernels): only with RAILLDV_BENCH_SMOKE=all
LONG = {"recordings", "scale"}
_LONG_SKIP = pytest.mark.skipif(os.environ.get("RAILLDV_BENCH_SMOKE") != "all",
                                reason="35-65 s quick suite; set RAILLDV_BENCH_SMOKE=all")


def _marks(suite: str):
    if suite in LONG:
        return [pytest.mark.slow, _LONG_SKIP]
    return [pytest.mark.slow] if suite in SLOW else []


def _check_rows(rows: list[BenchRow], suite: str) -> None:
    assert rows, f"suite {suite} gave no rows"
    for row in rows:
        assert row.suite == suite and row.name and row.unit
        assert math.isfinite(row.throughput) and row.throughput > 0, row
        if row.baseline is not None:
            assert math.isfinite(row.baseline) and row.baseline > 0, row
            assert row.baseline_name
            assert row.ratio == pytest.approx(row.throughput / row.baseline, rel=1e-12)
        else:
            assert row.ratio is None
        if row.seconds is not None:
            assert math.isfinite(row.seconds) and row.seconds > 0, row
        for key, value in row.extra.items():  # NaN: not applicable (e.g. serial worker RSS)
            assert math.isnan(value) or (math.isfinite(value) and value >= 0), (key, value)


@pytest.mark.parametrize("suite", [pytest.param(s, marks=_marks(s)) for s in SUITES])
def test_every_suite_gives_finite_positive_rows(suite, monkeypatch):
    from threadpoolctl import threadpool_limits

    monkeypatch.setenv("RAILLDV_BENCH_SCALE_S", "5")
    with threadpool_limits(limits=1):  # as the command does
        rows = importlib.import_module(SUITES[suite]).run(quick=True)
    _check_rows(rows, suite)


def test_bench_command_prints_and_writes_the_rows(tmp_path):
    from railldv.cli import app

    csv = tmp_path / "bench.csv"
    result = CliRunner().invoke(app, ["bench", "speckle", "--quick", "--csv", str(csv)])
    assert result.exit_code == 0, result.output
    assert "railldv bench" in result.output and "suite" in result.output
    frame = pd.read_csv(csv)
    assert len(frame) > 0 and set(frame.suite) == {"speckle"}
    assert (frame.throughput > 0).all() and frame.throughput.map(math.isfinite).all()
    timed = frame.baseline.notna()
    assert (frame.baseline[timed] > 0).all()
    assert ((frame.ratio[timed] - frame.throughput[timed] / frame.baseline[timed]).abs()
            <= 1e-9 * frame.ratio[timed]).all()
    # one printed table row per case (the cells wrap at the runner's 80 columns)
    assert result.output.count("\n│ speck") == len(frame), result.output


def test_unknown_suite_is_refused():
    from railldv.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="unknown bench suite"):
        run_suites(["nope"], quick=True)


def test_interleaved_timing_takes_the_runs_in_turn():
    """Every callable runs in every round, in turn (a slow spell falls on all alike), at
    least ``rounds`` times, and its best time is the least of its own runs."""
    from railldv.bench import best_wall_and_cpu_interleaved

    calls: list[str] = []

    def sleeper(name: str, seconds: float):
        def run():
            calls.append(name)
            time.sleep(seconds)
        return run

    best = best_wall_and_cpu_interleaved({"a": sleeper("a", 0.002), "b": sleeper("b", 0.0)},
                                         rounds=3, min_total_s=0.0)
    assert calls == ["a", "b"] * 3
    assert best["a"][0] >= 0.002 > best["b"][0] >= 0.0
    assert best["a"][1] < best["a"][0]  # sleeping holds no CPU
