"""plot_receptance: |H| in dB re 1 m/N and the phase in degrees, f_pp marked."""

from __future__ import annotations

import numpy as np
from _viz_checks import draws_into_given_axes, is_own_figure, legend_labels, line, xy

from railldv.config import load_config
from railldv.dynamics.receptance import track_receptance
from railldv.viz.receptance import plot_receptance


def _rec():
    cfg = load_config("vtrack")
    x0 = 12.5 * cfg.track.sleeper_spacing_m
    return track_receptance(cfg, np.geomspace(20, 8000, 50), x0, response_x_m=[x0, 12 * 0.1258])


def test_magnitude_and_phase_in_the_stated_units():
    rec = _rec()
    fig = plot_receptance(rec)
    is_own_figure(fig, (8, 6), 120)
    ax_m, ax_p = fig.axes
    labels = legend_labels(ax_m)
    assert labels[0].startswith("point") and labels[1].startswith("transfer")
    f, db = xy(line(ax_m, labels[0]))
    np.testing.assert_allclose(f, rec.frequency_hz)
    np.testing.assert_allclose(db, 20 * np.log10(np.abs(rec.receptance_m_per_n[:, 0])))
    _, deg = xy(ax_p.get_lines()[1])
    np.testing.assert_allclose(deg, np.degrees(np.angle(rec.receptance_m_per_n[:, 1])))
    assert ax_m.get_ylabel() == "receptance |H| [dB re 1 m/N]"
    assert ax_p.get_xlabel() == "frequency [Hz]" and ax_p.get_ylabel() == "phase [deg]"
    assert any(np.allclose(ln.get_xdata(), rec.pinned_pinned_hz) for ln in ax_m.get_lines())


def test_draws_into_given_axes():
    rec = _rec()
    draws_into_given_axes(lambda **kw: plot_receptance(rec, **kw), 2, 1)
