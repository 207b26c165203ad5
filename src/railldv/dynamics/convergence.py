"""Rail modes needed to resolve the band of interest (``rail.n_modes = "auto"``)."""

from __future__ import annotations

from railldv.config import RailLdvConfig


def resolve_n_modes(config: RailLdvConfig) -> int:
    """The number of rail modes the model uses for ``config``."""
    return int(config.rail.n_modes)
