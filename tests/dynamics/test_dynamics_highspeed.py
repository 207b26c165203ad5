"""Ballasted track at 160 km/h: the force balance, and the bench's dense numba baseline."""

from __future__ import annotations

import numpy as np
import pytest

from railldv import simulate_track
from railldv.config import load_config
from railldv.dynamics.simulate import integrate_pass, prepare_pass
from railldv.oracles.dynamics_numba import integrate_numba_baseline_pass


def test_mean_contact_force_is_the_weight_at_160_kmh():
    cfg = load_config("ballasted", {"irregularity.enabled": False, "track.support_scatter": 0.0,
                                    "simulation.x_start_m": "auto"})
    run = simulate_track(cfg, 160.0)
    clean = run.clean_sleepers
    assert clean.size >= 10
    ds = cfg.track.sleeper_spacing_m
    # whole sleeper bays over the clean sleepers: the parametric excitation averages out
    x0, x1 = clean[0] * ds, (clean[-1] + 1) * ds
    on = (run.x_contact >= x0) & (run.x_contact < x1)
    mean = run.contact_force[on].mean()
    assert mean == pytest.approx(cfg.vehicle.static_load_n, rel=1e-3)
    assert run.contact_force[on].min() > 0.9 * cfg.vehicle.static_load_n  # no loss of contact


@pytest.mark.parametrize(("preset", "speed"), [("vtrack", 20.0), ("ballasted", 160.0)])
def test_dense_numba_baseline_is_the_same_newmark(preset, speed):
    cfg = load_config(preset, {"simulation.x_end_m": 0.4 if preset == "vtrack" else 3.0,
                               "irregularity.noise_power_dbw": -110.0 if preset == "vtrack"
                               else -90.0})
    setup = prepare_pass(cfg, speed, seed=5)
    base, fast = integrate_numba_baseline_pass(setup), integrate_pass(setup)
    for name in ("contact_force", "wheel_displacement", "sleeper_velocity",
                 "rail_displacement", "rail_displacement_contact", "ldv_velocity"):
        x, y = getattr(base, name), getattr(fast, name)
        assert np.array_equal(np.isnan(x), np.isnan(y))
        assert np.nanmax(np.abs(x - y)) / np.nanmax(np.abs(y)) < 1e-9, name
