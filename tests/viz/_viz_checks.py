"""What the viz tests look at in a drawn figure: line data, labels, legends, where it went."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure


def line(ax: Axes, label: str):
    """The one line labelled ``label`` in ``ax``."""
    found = [ln for ln in ax.get_lines() if ln.get_label() == label]
    assert len(found) == 1, (label, [ln.get_label() for ln in ax.get_lines()])
    return found[0]


def data_lines(ax: Axes) -> list:
    """Lines with data (not axhline/axvline, whose data are in axes coordinates)."""
    return [ln for ln in ax.get_lines()
            if ln.get_transform() is ax.transData and len(ln.get_xdata()) > 2]


def xy(ln) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)


def legend_labels(ax: Axes) -> list[str]:
    legend = ax.get_legend()
    assert legend is not None, f"no legend on {ax.get_title() or ax.get_ylabel()!r}"
    return [t.get_text() for t in legend.get_texts()]


def errorbar(ax: Axes, label: str | None = None, index: int | None = None):
    """(x, y, half-length of the error bar) of an errorbar series, by label or position."""
    containers = [c for c in ax.containers if hasattr(c, "has_yerr")]
    if label is not None:
        containers = [c for c in containers if c.get_label() == label]
        assert len(containers) == 1, label
        c = containers[0]
    else:
        c = containers[index]
    x, y = xy(c.lines[0])
    segments = c.lines[2][0].get_segments()
    half = np.array([abs(s[1][1] - s[0][1]) / 2 for s in segments])
    return x, y, half


def is_own_figure(fig: Any, figsize: tuple[float, float], dpi: float) -> None:
    """A Figure of the stated size and dpi that pyplot never saw."""
    assert isinstance(fig, Figure)
    assert fig.canvas.manager is None  # pyplot-made figures have a manager
    np.testing.assert_allclose(fig.get_size_inches(), figsize)
    assert fig.dpi == dpi


def _drawing(ax: Axes) -> tuple:
    lines = tuple((ln.get_label(), tuple(np.asarray(ln.get_xdata(), float).tolist()),
                   tuple(np.asarray(ln.get_ydata(), float).tolist())) for ln in ax.get_lines())
    images = tuple(np.asarray(im.get_array()).tobytes() for im in ax.images)
    return lines, images, ax.get_xlabel(), ax.get_ylabel(), ax.get_title()


def draws_into_given_axes(plot: Callable[..., Figure], nrows: int, ncols: int,
                          extra_axes: int = 0) -> Figure:
    """``plot(axes=...)`` draws into the caller's axes what it draws on its own figure.

    Returns the caller's figure: no new figure, no figure-level title or layout on it,
    and ``extra_axes`` more axes (a colour bar) than the caller made.
    """
    own = plot()
    fig = Figure()
    given = fig.subplots(nrows, ncols, squeeze=False)
    layout = vars(fig.subplotpars).copy()
    assert plot(axes=given) is fig
    assert len(fig.axes) == nrows * ncols + extra_axes
    assert fig.get_suptitle() == ""
    assert vars(fig.subplotpars) == layout  # no tight_layout of the caller's figure
    for mine, theirs in zip(own.axes[:nrows * ncols], given.ravel(), strict=True):
        assert _drawing(theirs) == _drawing(mine)
    assert any(ax.get_lines() or ax.images or ax.collections for ax in given.ravel())
    return fig
