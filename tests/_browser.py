"""Headless Chromium for report-rendering tests (skips cleanly where Chromium is absent)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("headless Chromium is not installed (CI installs it)")


def render(html_path: Path, png_path: Path, *, width: int = 1200, height: int = 2400) -> str:
    """Screenshot ``html_path`` into ``png_path`` and return the rendered DOM."""
    exe = chromium()
    url = html_path.resolve().as_uri()
    with tempfile.TemporaryDirectory() as profile:
        common = [exe, *FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}"]
        subprocess.run(
            [*common, f"--screenshot={png_path}", url],
            check=True, capture_output=True, timeout=120,
        )
        dom = subprocess.run(
            [*common, "--dump-dom", url], check=True, capture_output=True, text=True, timeout=120
        ).stdout
    return dom
