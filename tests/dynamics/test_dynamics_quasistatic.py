"""Quasi-static oracle: a slow pass over a smooth, nominal track is the static solution."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.dynamics import simulate_track
from railldv.oracles.dynamics import flexibility_static


@pytest.fixture(scope="module")
def slow_pass(smooth_nominal):
    return simulate_track(smooth_nominal, 2.0, sleepers=[12])


def test_contact_force_is_the_vehicle_weight(slow_pass, smooth_nominal):
    weight = smooth_nominal.vehicle.static_load_n
    deviation = np.max(np.abs(slow_pass.contact_force / weight - 1))
    assert deviation < 0.01  # measured 0.04 %
    assert slow_pass.contact_force[0] == weight


def test_middle_sleeper_follows_the_exact_static_influence_line(slow_pass, smooth_nominal):
    """Flexibility method (beam influence functions, springs k_r and k_s in series)."""
    cfg = smooth_nominal
    weight = cfg.vehicle.static_load_n
    x12 = slow_pass.sleeper_positions[12]
    peak_exact = flexibility_static(cfg, weight, x12)[1][12]
    simulated = slow_pass.sleeper_displacement[:, 0]
    assert simulated.max() == pytest.approx(peak_exact, rel=0.02)  # measured -0.91 %
    assert slow_pass.x_contact[np.argmax(simulated)] == pytest.approx(x12, abs=0.005)
    # the whole influence line, and the rail above the sleeper (R / k_eq)
    every = slice(0, None, 4000)
    exact = np.array([flexibility_static(cfg, weight, x)[1][12]
                      for x in slow_pass.x_contact[every]])
    assert np.max(np.abs(simulated[every] - exact)) < 0.02 * peak_exact
    k_r, k_s = cfg.track.rail_pad_stiffness_n_per_m, cfg.track.sleeper_pad_stiffness_n_per_m
    rail_exact = flexibility_static(cfg, weight, x12)[0][12] * (k_r + k_s) / (k_r * k_s)
    assert slow_pass.rail_displacement.max() == pytest.approx(rail_exact, rel=0.02)
