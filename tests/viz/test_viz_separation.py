"""plot_separation: the four signals in mm/s over ms and their spectra, f_L/f_H marked."""

from __future__ import annotations

import numpy as np
import pytest
from _viz_checks import draws_into_given_axes, is_own_figure, legend_labels, line, xy

from railldv import separate
from railldv.config import load_config
from railldv.viz.separation import plot_separation

FS_HZ = 20e3


@pytest.fixture(scope="module")
def sep():
    rng = np.random.default_rng(2)
    t = np.arange(2000) / FS_HZ
    x = 1e-3 * np.sin(2 * np.pi * 150 * t) + 5e-5 * rng.standard_normal(t.size)
    spikes = rng.choice(t.size, 40, replace=False)
    x[spikes] += 5e-3 * rng.standard_normal(spikes.size)
    return separate(x, FS_HZ, load_config("vtrack").separation)


def test_signals_and_spectra_in_mm_per_s(sep):
    fig = plot_separation(sep)
    is_own_figure(fig, (11, 8.5), 120)
    grid = np.array(fig.axes).reshape(4, 2)
    t_ms = np.arange(len(sep)) / FS_HZ * 1e3
    f_max = min(FS_HZ / 2, 5 * sep.params.f_high_hz)
    for (ax_t, ax_f), signal in zip(grid, (sep.raw, sep.imputed, sep.vibration, sep.noise),
                                    strict=True):
        x, y = xy(ax_t.get_lines()[0])
        np.testing.assert_allclose(x, t_ms)
        np.testing.assert_allclose(y, signal * 1e3)
        assert ax_t.get_ylabel().endswith("[mm/s]")
        freq = np.fft.rfftfreq(signal.size, 1 / FS_HZ)
        amp = np.abs(np.fft.rfft(np.nan_to_num(signal))) * 2 / signal.size
        f, a = xy(ax_f.get_lines()[0])
        np.testing.assert_allclose(f, freq[freq <= f_max])
        np.testing.assert_allclose(a, amp[freq <= f_max] * 1e3)
        assert ax_f.get_ylabel() == "amplitude [mm/s]"
        marked = sorted(ln.get_xdata()[0] for ln in ax_f.get_lines()[1:])
        assert marked == sorted(f for f in (sep.params.f_low_hz, sep.params.f_high_hz) if f > 0)
    assert sep.labelled.any()
    x, y = xy(line(grid[1, 0], "replaced samples"))
    np.testing.assert_allclose(x, t_ms[sep.labelled])
    np.testing.assert_allclose(y, sep.imputed[sep.labelled] * 1e3)
    assert legend_labels(grid[1, 0]) == ["replaced samples"]
    assert (grid[3, 0].get_xlabel(), grid[3, 1].get_xlabel()) == ("time [ms]", "frequency [Hz]")
    assert f"P = {sep.params.spike_percent:g} %" in fig.get_suptitle()
    assert plot_separation(sep, title="rec.h5:ldv").get_suptitle() == "rec.h5:ldv"


def test_draws_into_given_axes(sep):
    draws_into_given_axes(lambda **kw: plot_separation(sep, **kw), 4, 2)
