"""Shared fixtures: the paper's tables from ../shared/paper when present, else the embedded copy."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

# the recording fixtures (make_recording, recording, passages), shared by io/, processing/, runs/
pytest_plugins = ["_recordings"]

DATA = Path(__file__).parent / "data"


def _paper_table(name: str) -> pd.DataFrame:
    return pd.read_csv(DATA / name)


@pytest.fixture(scope="session")
def table_a1() -> pd.DataFrame:
    return _paper_table("tableA1-track-parameters.csv")


@pytest.fixture(scope="session")
def table_b1() -> pd.DataFrame:
    return _paper_table("tableB1-speckle-parameters.csv")


@pytest.fixture(scope="session")
def table_1() -> pd.DataFrame:
    return _paper_table("table1-separation-performance.csv")
