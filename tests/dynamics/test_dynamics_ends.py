"""Absorbing ends: the recorded sleepers see an infinite rail; the paper's finite rail rings."""

from __future__ import annotations

import numpy as np
import pytest
from _track_references import discrete_rail_receptance

from railldv import simulate_track
from railldv.config import load_config
from railldv.dynamics.convergence import pinned_pinned_frequency_hz
from railldv.dynamics.entry import clean_sleepers
from railldv.dynamics.model import absorbing_profile, draw_supports
from railldv.dynamics.receptance import track_receptance

# (preset, sleepers, absorbing sleepers at each end): the shortest tracks found to hold 0.5 dB
ABSORBING = {"vtrack": (25, 5), "ballasted": (51, 16)}


def absorbing(preset, n_absorbing=None):
    n_s, n_a = ABSORBING[preset]
    return load_config(preset, {
        "track.support_scatter": 0.0, "track.n_sleepers": n_s, "rail.n_modes": "auto",
        "track.absorbing_end_sleepers": n_a if n_absorbing is None else n_absorbing,
        "simulation.x_start_m": "auto"})


def worst_db_over_clean_sleepers(cfg):
    f_pp = pinned_pinned_frequency_hz(cfg.rail, cfg.track)
    f = np.geomspace(50.0, 0.9 * f_pp, 50)
    infinite = discrete_rail_receptance(cfg, f, 301, 0, [0])[:, 0]
    ds = cfg.track.sleeper_spacing_m
    worst = 0.0
    for i in clean_sleepers(cfg, 20.0):
        h = track_receptance(cfg, f, (i + 0.5) * ds).receptance_m_per_n[:, 0]
        worst = max(worst, float(np.abs(20 * np.log10(np.abs(h / infinite))).max()))
    return worst


@pytest.mark.parametrize("preset", ["vtrack", "ballasted"])
def test_receptance_over_clean_sleepers_is_the_infinite_rails(preset):
    cfg = absorbing(preset)
    assert clean_sleepers(cfg, 20.0).size >= 10
    assert worst_db_over_clean_sleepers(cfg) < 0.5


def test_the_papers_finite_rail_rings():
    assert worst_db_over_clean_sleepers(absorbing("vtrack", 0)) > 1.5


def test_absorbing_profile_is_graded_and_symmetric():
    cfg = absorbing("vtrack")
    profile = absorbing_profile(cfg.track)
    np.testing.assert_allclose(profile[:5], 10.0 * (np.arange(5, 0, -1) / 5) ** 2)
    np.testing.assert_array_equal(profile, profile[::-1])
    assert not profile[5:-5].any()
    run = simulate_track(cfg.with_overrides({"simulation.x_end_m": 1.0}), 20.0, seed=2)
    scattered = draw_supports(cfg.track, 2)
    np.testing.assert_allclose(run.supports.rail_pad_damping_n_s_per_m,
                               scattered.rail_pad_damping_n_s_per_m * (1 + profile))
    np.testing.assert_allclose(run.supports.sleeper_pad_stiffness_n_per_m,
                               scattered.sleeper_pad_stiffness_n_per_m)
    assert clean_sleepers(cfg, 20.0).min() >= 5


def test_too_many_absorbing_sleepers_is_a_config_error():
    from railldv.errors import ConfigError

    with pytest.raises(ConfigError, match=r"absorbing_end_sleepers"):
        load_config("vtrack", {"track.absorbing_end_sleepers": 13})
