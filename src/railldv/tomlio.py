"""Minimal TOML writer for configuration tables (scalars, flat lists, one level of tables).

The standard library reads TOML (``tomllib``) but does not write it; our
configs are two levels deep with scalar values, so a small writer is enough
and avoids a dependency. Floats are written with ``repr`` so they read back
bit-identically.
"""

from __future__ import annotations

import math
from typing import Any


def _scalar(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
        return f'"{escaped}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_scalar(v) for v in value) + "]"
    if isinstance(value, dict):  # an inline table (e.g. one of a list of track defects)
        return "{" + ", ".join(f"{k} = {_scalar(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def dumps(data: dict[str, Any]) -> str:
    """Serialise ``data`` (top-level scalars, then one table per dict value)."""
    lines = [f"{k} = {_scalar(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for key, table in data.items():
        if isinstance(table, dict):
            if lines:
                lines.append("")
            lines.append(f"[{key}]")
            for k, v in table.items():
                if isinstance(v, dict):
                    raise TypeError(f"nested table {key}.{k} is not supported")
                lines.append(f"{k} = {_scalar(v)}")
    return "\n".join(lines) + "\n"
