"""Exception types raised by railldv.

Every error a user can cause derives from :class:`RailLdvError`; the CLI turns
these into one clear line and a non-zero exit code. Messages say what is wrong
and how to fix it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pydantic import ValidationError

#: Longest shown offending value (its repr is cut beyond this many characters).
_MAX_SHOWN = 60


class RailLdvError(Exception):
    """Base class of every error railldv raises on purpose."""


class ConfigError(RailLdvError, ValueError):
    """A configuration file, preset or override is invalid (unknown key, bad value)."""


class InvalidParameterError(RailLdvError, ValueError):
    """A function argument is out of range (speed <= 0, duration <= 0, ...)."""


class InputSignalError(RailLdvError, ValueError):
    """An input array is unusable (empty, non-finite, too short, wrong shape)."""


class RecordingError(RailLdvError, ValueError):
    """A recording file is missing a field, has a wrong dtype/unit, or is corrupt."""


class SimulationError(RailLdvError, RuntimeError):
    """A simulation failed numerically (non-finite state, no contact solution)."""


class ParallelError(RailLdvError, RuntimeError):
    """A parallel run could not start or a task failed (e.g. unreachable scheduler)."""


class StoreError(RailLdvError, RuntimeError):
    """The results database or an output file could not be written or read."""


def format_validation_error(exc: ValidationError, heading: str, *, prefix: str = "",
                            root: str = "(top level)", see: str | None = None) -> str:
    """railldv's one-line message for a pydantic :class:`~pydantic.ValidationError`.

    ``"{heading}: {path}: {problem} (got {value!r}); ..."``, one part per error:

    - ``path`` is the dotted field path after ``prefix`` (e.g. ``"process."``), or
      ``root`` for an error of the whole object;
    - ``problem`` is pydantic's message without its ``"Value error, "``; an unknown key
      reads ``unknown key (check the spelling; see {see})``, without its value;
    - the offending value is shown unless it is a whole table (a mapping).
    """
    parts = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"])
        path = f"{prefix}{loc}" if loc else (prefix.rstrip(".") or root)
        if err["type"] == "extra_forbidden":
            fix = "check the spelling" + (f"; see {see}" if see else "")
            parts.append(f"{path}: unknown key ({fix})")
            continue
        problem = err["msg"].removeprefix("Value error, ")
        value = err.get("input")
        shown = "" if isinstance(value, Mapping) else f" (got {_short_repr(value)})"
        parts.append(f"{path}: {problem}{shown}")
    return f"{heading}: " + "; ".join(parts)


def _short_repr(value: object) -> str:
    text = repr(value)
    return text if len(text) <= _MAX_SHOWN else text[: _MAX_SHOWN - 3] + "..."
