"""What reprocessing a stored recording replaces, in one line for the terminal.

``railldv process`` replaces a recording's rows when its run key or file changed (or with
``--force``); :func:`replacement_note` says so instead of doing it silently: how many rows,
processed when, with which settings, and which settings or which file changed.
"""

from __future__ import annotations

import json
import tomllib
from typing import Any

#: Changed settings named in the note at most (the rest are counted).
MAX_NAMED = 3


def _flat(toml_text: str) -> dict[str, Any]:
    try:
        data = tomllib.loads(toml_text or "")
    except tomllib.TOMLDecodeError:
        return {}
    out: dict[str, Any] = {}

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, dict):
            for key, item in value.items():
                walk(f"{prefix}{key}.", item)
        else:
            out[prefix[:-1]] = value

    walk("", data)
    return out


def changed_settings(old_toml: str, new_toml: str) -> list[str]:
    """``key: old -> new`` for every setting that differs between two run keys."""
    old, new = _flat(old_toml), _flat(new_toml)
    return [f"{key}: {old.get(key, '(unset)')} -> {new.get(key, '(unset)')}"
            for key in sorted(old.keys() | new.keys()) if old.get(key) != new.get(key)]


def replacement_note(previous: dict[str, Any], run_toml: str, fingerprint: str | None) -> str:
    """``replaced 580 rows of synth-1 processed on 2026-12-16 19:03 with gaussian weighting
    (process.weighting: gaussian -> centre)``; ``previous`` is the stored ``recordings`` row."""
    old = _flat(previous.get("config_toml") or "")
    when = str(previous.get("processed_utc") or "an unknown date")[:16]
    weighting = old.get("process.weighting")
    how = f" with {weighting} weighting" if weighting else ""
    changes = changed_settings(previous.get("config_toml") or "", run_toml)
    try:
        stored_fp = json.loads(previous.get("message") or "{}").get("fingerprint")
    except (ValueError, AttributeError):
        stored_fp = None
    why = changes[:MAX_NAMED]
    if len(changes) > MAX_NAMED:
        why.append(f"{len(changes) - MAX_NAMED} more setting(s)")
    if stored_fp != fingerprint:
        why.append("the file changed")
    if not why:
        why.append("same settings and file, --force")
    return (f"replaced {previous.get('n_sleepers', 0)} rows of {previous['recording_id']} "
            f"processed on {when}{how} ({'; '.join(why)})")
