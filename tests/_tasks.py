"""Module-level task functions for the parallel tests (they must pickle)."""

from __future__ import annotations

import numpy as np

from railldv.rng import generator


def noisy_sum(task: tuple[int, int]) -> np.ndarray:
    seed, index = task
    rng = generator(seed, "test-task", index)
    return np.cumsum(rng.standard_normal(64)) * (index + 1)


def fail_on_three(index: int) -> int:
    if index == 3:
        raise ZeroDivisionError("task three is broken")
    return index


def kill_worker_once(task):
    """Block task that SIGKILLs its own process the first time (marker file in the env)."""
    import os
    import signal
    from pathlib import Path

    from railldv.runs import checkpoint

    marker = Path(os.environ["RAILLDV_TEST_KILL_MARKER"])
    if not marker.exists():
        marker.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return checkpoint.process_block_checkpointed(task)


def kill_worker_always(task):
    """Block task that always SIGKILLs its own process."""
    import os
    import signal

    os.kill(os.getpid(), signal.SIGKILL)


def noisy_speed_task(task):
    """The study's speed task, warning first (in whichever process runs it)."""
    import warnings

    from railldv.studies.tasks import run_speed_task

    warnings.warn("Maximum Likelihood optimization failed to converge", UserWarning,
                  stacklevel=1)
    return run_speed_task(task)


def warn_twice(index: int) -> int:
    """Warns twice (the same line) and returns its index."""
    import warnings

    for _ in range(2):
        warnings.warn(f"overflow encountered in task {index % 2}", RuntimeWarning,
                      stacklevel=1)
    return index
