"""plot_run: force in kN against the static load, velocities in mm/s, the LDV fragment."""

from __future__ import annotations

import numpy as np
import pytest
from _viz_checks import draws_into_given_axes, is_own_figure, legend_labels, line, xy

from railldv import simulate_track
from railldv.config import load_config
from railldv.viz.dynamics import plot_run


@pytest.fixture(scope="module")
def run():
    # A short pass over the middle sleeper, so the LDV fragment on it is not empty.
    cfg = load_config("vtrack", {"simulation.x_start_m": 1.3, "simulation.x_end_m": 1.7})
    return simulate_track(cfg, 25.0, seed=0)


def test_force_and_velocities_in_the_stated_units(run):
    fig = plot_run(run)
    is_own_figure(fig, (9, 6), 120)
    ax_f, ax_v = fig.axes
    t, force_kn = xy(line(ax_f, "contact force $F_c$"))
    np.testing.assert_array_equal(t, run.t)
    np.testing.assert_allclose(force_kn, run.contact_force / 1e3)
    static = line(ax_f, "static wheel load $W$").get_ydata()
    np.testing.assert_allclose(static, run.config.vehicle.static_load_n / 1e3)
    assert ax_f.get_ylabel() == "force [kN]"
    middle = run.sleeper_positions.size // 2
    _, v = xy(line(ax_v, f"sleeper {middle} velocity"))
    np.testing.assert_allclose(v, run.sleeper_velocity[:, run.column(middle)] * 1e3)
    fragment = run.fragment(middle)
    assert fragment.t.size > 0
    t_ldv, v_ldv = xy(line(ax_v, "measured by the LDV (Eq. 6)"))
    np.testing.assert_array_equal(t_ldv, fragment.t)
    np.testing.assert_allclose(v_ldv, fragment.velocity * 1e3)
    assert (ax_v.get_xlabel(), ax_v.get_ylabel()) == ("time [s]", "velocity [mm/s]")
    assert len(legend_labels(ax_f)) == 2 and len(legend_labels(ax_v)) == 2
    assert ax_f.get_title() == "vtrack track, 25 km/h, seed 0"


def test_draws_into_given_axes(run):
    draws_into_given_axes(lambda **kw: plot_run(run, **kw), 2, 1)
