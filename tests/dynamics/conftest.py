"""Fixtures of the dynamics tests."""

from __future__ import annotations

import pytest

from railldv.config import RailLdvConfig, load_config


@pytest.fixture(scope="session")
def smooth_nominal() -> RailLdvConfig:
    """vtrack with a smooth rail and nominal supports."""
    return load_config("vtrack", {"irregularity.enabled": False, "track.support_scatter": 0.0})
