"""The one way a figure becomes a PNG file: atomically, at the figure's own resolution."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from railldv.fileio import atomic_path

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def save_figure(fig: Figure, path: str | os.PathLike, *, dpi: float | None = None,
                tight: bool = False) -> Path:
    """Write ``fig`` as a PNG at ``path`` and return the path.

    The PNG goes to a temporary file next to ``path`` and is renamed over it only once
    complete, so a drawing error leaves an existing file as it was and no partial file.
    ``dpi`` defaults to the figure's own (the figures of :mod:`railldv.viz` are made at
    the resolution they are saved at, so a notebook shows what the report shows);
    ``tight`` crops the PNG to what is drawn (``bbox_inches="tight"``). The Agg canvas
    renders the PNG whatever backend is active, and no backend is chosen or switched.
    """
    dest = Path(path)
    with atomic_path(dest) as tmp:
        fig.savefig(tmp, format="png", dpi=fig.dpi if dpi is None else dpi,
                    bbox_inches="tight" if tight else None)
    return dest
