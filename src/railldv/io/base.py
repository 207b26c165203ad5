"""What every source reader provides: named channels as sliceable arrays."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from railldv.errors import RecordingError


class Source:
    """A source file opened for import; channels are looked up by name.

    ``channel`` returns a numpy array or a lazy array-like (``shape``, ``dtype``,
    slicing) of shape (n,) or (n, k) with samples along axis 0.
    """

    format = "?"

    def __init__(self, path: Path) -> None:
        self.path = path

    def names(self) -> list[str]:
        """Every channel name, for error messages."""
        raise NotImplementedError

    def channel(self, name: str, field: str = "channel") -> Any:
        """The channel called ``name``; raises :class:`RecordingError` naming the choices."""
        raise NotImplementedError

    def rate_hint(self, name: str) -> tuple[float | None, float]:
        """(fs_hz, t0_s) stored with the channel in the file, if any."""
        return None, 0.0

    def close(self) -> None:
        """Release the file."""

    def missing(self, name: str, field: str) -> RecordingError:
        """The error for an unknown channel name."""
        names = self.names()
        shown = ", ".join(repr(n) for n in names[:30]) + (" ..." if len(names) > 30 else "")
        return RecordingError(
            f"{self.path}: {field}: channel {name!r} not found; the file has: {shown or 'none'}"
        )
