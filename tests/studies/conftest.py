"""The quick study run once per session through the CLI, shared by the tests of its files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def quick_study_dir(tmp_path_factory) -> Path:
    """Output folder of ``railldv study --quick --speeds 4,20 --sleepers 3 --workers 1``."""
    root = tmp_path_factory.mktemp("quick-study")
    out = root / "study"
    proc = subprocess.run([sys.executable, "-m", "railldv", "study", "--quick", "--speeds",
                           "4,20", "--sleepers", "3", "--workers", "1", "--out", str(out)],
                          capture_output=True, text=True, cwd=root, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return out
