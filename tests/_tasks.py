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
