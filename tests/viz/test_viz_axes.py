"""Caller's axes: counted, from one figure, and the saveable root figure is returned."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from railldv.viz import save_figure
from railldv.viz.speckle import plot_speckle_noise

NOISE = 1e-3 * np.sin(np.arange(1000) / 7)


def test_the_wrong_number_of_axes_is_refused():
    fig = Figure()
    with pytest.raises(ValueError, match="2 x 1 axes; got 3"):
        plot_speckle_noise(NOISE, 10e3, 5.0, axes=fig.subplots(1, 3))


def test_axes_of_two_figures_are_refused():
    a, b = Figure().subplots(), Figure().subplots()
    with pytest.raises(ValueError, match="one figure"):
        plot_speckle_noise(NOISE, 10e3, 5.0, axes=[a, b])


def test_axes_in_a_subfigure_return_the_figure_that_saves(tmp_path):
    fig = Figure(figsize=(8, 4))
    left, _ = fig.subfigures(1, 2)
    got = plot_speckle_noise(NOISE, 10e3, 5.0, axes=left.subplots(2, 1))
    assert got is fig
    assert save_figure(got, tmp_path / "f.png").stat().st_size > 5_000
