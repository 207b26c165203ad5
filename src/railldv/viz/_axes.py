"""Axes to draw into: a new :class:`~matplotlib.figure.Figure` or the caller's axes.

A new figure is made with the object API, not pyplot, so it is never registered with
pyplot's figure manager and no backend is chosen: drawing leaves a notebook's or an
application's matplotlib state as it was.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure


@dataclass
class Panels:
    """The figure and an ``(nrows, ncols)`` array of its axes; ``own`` if made here."""

    fig: Figure
    axes: np.ndarray
    own: bool

    def finish(self, title: str = "", *, tight_layout: bool = False, **title_kw: Any) -> Figure:
        """Figure-level title and layout, only on a figure made here (the caller's figure
        is the caller's to title and lay out), and the figure."""
        if self.own:
            if title:
                self.fig.suptitle(title, **title_kw)
            if tight_layout:
                self.fig.tight_layout()
        return self.fig


def panels(axes: Any, nrows: int, ncols: int, *, figsize: tuple[float, float], dpi: float,
           **subplots_kw: Any) -> Panels:
    """``axes`` reshaped to ``(nrows, ncols)`` (row-major), or a new figure's.

    ``subplots_kw`` (``sharex``, ``gridspec_kw``) and ``layout`` apply to a new figure
    only; caller's axes are drawn into as they are. They must be ``nrows * ncols`` axes
    of one figure.
    """
    if axes is None:
        # Imported only when a figure is drawn: importing railldv, its reports or its
        # CLI does not load matplotlib.
        from matplotlib.figure import Figure

        layout = subplots_kw.pop("layout", None)
        fig = Figure(figsize=figsize, dpi=dpi, layout=layout)
        grid = fig.subplots(nrows, ncols, squeeze=False, **subplots_kw)
        return Panels(fig, grid, True)
    grid = np.asarray(axes, dtype=object).ravel()
    if grid.size != nrows * ncols:
        raise ValueError(f"this figure draws into {nrows} x {ncols} axes; got {grid.size}")
    # ``ax.figure`` of axes in a subfigure is the subfigure; ``.figure`` of that is the
    # root Figure, the one that can be saved.
    roots = {id(ax.figure.figure) for ax in grid}
    if len(roots) != 1:
        raise ValueError("the axes to draw into must belong to one figure")
    return Panels(grid[0].figure.figure, grid.reshape(nrows, ncols), False)
