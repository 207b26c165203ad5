"""Provenance: package version and processing history recorded beside every result."""

from __future__ import annotations

import datetime as _dt
import platform
from importlib import metadata
from typing import Any


def package_version() -> str:
    """Installed railldv version (``0+unknown`` when run from a bare source tree)."""
    try:
        return metadata.version("railldv")
    except metadata.PackageNotFoundError:
        return "0+unknown"


def history_entry(step: str, **params: Any) -> dict[str, Any]:
    """One processing-history record: what ran, with which parameters, by which version."""
    return {
        "step": step,
        "params": params,
        "railldv_version": package_version(),
        "python": platform.python_version(),
        "utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }
