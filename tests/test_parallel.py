"""Serial, process-pool and Dask runs give identical, ordered results."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from railldv.errors import InvalidParameterError, ParallelError
from railldv.parallel import Execution, run_tasks

sys.path.insert(0, str(Path(__file__).parent))
from _tasks import fail_on_three, noisy_sum

TASKS = [(11, i) for i in range(7)]


def test_serial_and_processes_are_bit_identical():
    serial = run_tasks(noisy_sum, TASKS, Execution(workers=1))
    seen = []
    pooled = run_tasks(noisy_sum, TASKS, Execution(workers=2),
                       progress=lambda done, total: seen.append((done, total)))
    assert len(serial) == len(TASKS)
    for a, b in zip(serial, pooled, strict=True):
        assert np.array_equal(a, b)
    assert seen[-1] == (7, 7) and len(seen) == 7
    # Different tasks really differ (the comparison above is not vacuous).
    assert not np.array_equal(serial[0] * 2, serial[1])


@pytest.mark.slow
def test_dask_local_cluster_is_bit_identical():
    serial = run_tasks(noisy_sum, TASKS, Execution(workers=1))
    dask = run_tasks(noisy_sum, TASKS, Execution(dask_local=2))
    for a, b in zip(serial, dask, strict=True):
        assert np.array_equal(a, b)


def test_failing_task_is_reported_with_its_index():
    with pytest.raises(ParallelError, match="task 3 failed: ZeroDivisionError"):
        run_tasks(fail_on_three, list(range(5)), Execution(workers=2))


def test_unreachable_scheduler_is_a_clear_error():
    with pytest.raises(ParallelError, match="cannot reach the Dask scheduler"):
        run_tasks(noisy_sum, TASKS, Execution(scheduler="tcp://127.0.0.1:9", connect_timeout_s=2))


def test_bad_execution_settings():
    with pytest.raises(InvalidParameterError):
        Execution(workers=0)
    with pytest.raises(InvalidParameterError):
        Execution(scheduler="tcp://x:1", dask_local=2)
    assert run_tasks(noisy_sum, [], Execution(workers=2)) == []
    assert Execution(workers=1).describe() == "serial"


@pytest.mark.parametrize("execution", [
    pytest.param(Execution(workers=1), id="serial"),
    pytest.param(Execution(workers=2), id="processes"),
    pytest.param(Execution(dask_local=2), id="dask", marks=pytest.mark.slow)])
def test_on_result_receives_every_result_and_none_is_kept(execution):
    serial = run_tasks(noisy_sum, TASKS, Execution(workers=1))
    got: dict[int, object] = {}
    kept = run_tasks(noisy_sum, TASKS, execution,
                     on_result=lambda i, r: got.__setitem__(i, r))
    assert kept == [None] * len(TASKS)
    assert sorted(got) == list(range(len(TASKS)))
    for i, r in got.items():
        assert np.array_equal(r, serial[i])
