"""save_figure: the one writer of PNGs. Size and resolution, atomicity, no leftovers."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.artist import Artist
from matplotlib.figure import Figure
from matplotlib.image import imread

from railldv.viz import save_figure

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _size(path) -> tuple[int, int]:
    """(width, height) of a PNG in pixels."""
    height, width = imread(path).shape[:2]
    return width, height


def _figure(dpi: float = 120) -> Figure:
    fig = Figure(figsize=(4, 3), dpi=dpi)
    ax = fig.subplots()
    ax.plot(np.arange(10), np.arange(10) ** 2)
    ax.set(xlabel="x [s]", ylabel="y [m]")
    return fig


class _Failing(Artist):
    """An artist whose drawing fails, as a bad value deep in matplotlib would."""

    def draw(self, renderer) -> None:
        raise RuntimeError("drawing failed")


def test_writes_a_png_at_the_figures_own_dpi_or_the_given_one(tmp_path):
    path = save_figure(_figure(dpi=120), tmp_path / "a.png")
    assert path == tmp_path / "a.png"
    assert path.read_bytes().startswith(PNG_MAGIC)
    assert _size(path) == (480, 360)  # 4 x 3 in at 120 dpi
    assert _size(save_figure(_figure(dpi=120), tmp_path / "b.png", dpi=50)) == (200, 150)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.png"]


def test_tight_crops_to_what_is_drawn(tmp_path):
    fig = Figure(figsize=(6, 6), dpi=100)
    fig.text(0.5, 0.5, "small", ha="center")
    full = _size(save_figure(fig, tmp_path / "full.png"))
    tight = _size(save_figure(fig, tmp_path / "tight.png", tight=True))
    assert full == (600, 600)
    assert tight[0] < 200 and tight[1] < 100


def test_a_failed_drawing_keeps_the_existing_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "fig.png"
    save_figure(_figure(), path)
    before = path.read_bytes()
    broken = _figure()
    broken.add_artist(_Failing())
    with pytest.raises(RuntimeError, match="drawing failed"):
        save_figure(broken, path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]


def test_a_failed_first_drawing_leaves_nothing(tmp_path):
    broken = _figure()
    broken.add_artist(_Failing())
    with pytest.raises(RuntimeError):
        save_figure(broken, tmp_path / "sub" / "fig.png")
    assert list((tmp_path / "sub").iterdir()) == []
