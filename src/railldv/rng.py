"""Deterministic random streams keyed by (seed, task).

Every random draw in railldv comes from :func:`generator` so that a result is
bit-identical whatever runs it (serial, processes, Dask) and in whatever order.
Task keys are strings or integers; strings are hashed with a fixed hash
(BLAKE2b), never Python's salted ``hash``.
"""

from __future__ import annotations

import hashlib

import numpy as np

from railldv.errors import InvalidParameterError


def _key_to_int(key: str | int) -> int:
    if isinstance(key, bool):
        raise InvalidParameterError(f"task key {key!r} must be a str or int, not bool")
    if isinstance(key, int | np.integer):
        if key < 0:
            raise InvalidParameterError(f"task key {key} must be >= 0")
        return int(key)
    if isinstance(key, str):
        digest = hashlib.blake2b(key.encode("utf-8"), digest_size=8).digest()
        return int.from_bytes(digest, "little")
    raise InvalidParameterError(f"task key {key!r} must be a str or int")


def seed_sequence(seed: int, *task: str | int) -> np.random.SeedSequence:
    """SeedSequence for ``seed`` and the task path ``task`` (e.g. ``"speckle", 3``)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidParameterError(f"seed must be a non-negative integer, got {seed!r}")
    return np.random.SeedSequence([int(seed), *(_key_to_int(k) for k in task)])


def generator(seed: int, *task: str | int) -> np.random.Generator:
    """Independent ``numpy.random.Generator`` for ``seed`` and the task path ``task``."""
    return np.random.Generator(np.random.PCG64(seed_sequence(seed, *task)))
