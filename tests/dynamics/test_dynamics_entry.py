"""Clean entry: no car-body bounce over the clean sleepers, and which sleepers are clean."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railldv import simulate_track
from railldv.config import load_config
from railldv.dynamics.entry import clean_sleepers, entry_clear_m


def body_oscillation_pp_n(run, x_from, x_to):
    """Peak-to-peak of the contact force at the car-body frequency sqrt(k_v/m_v)/(2 pi).

    Least squares over the contact positions in [x_from, x_to] with a constant, the
    body frequency and the first five harmonics of sleeper passing (the smooth rail's
    own parametric excitation), so that only the body's bounce is measured.
    """
    vehicle = run.config.vehicle
    f_body = math.sqrt(vehicle.suspension_stiffness_n_per_m / vehicle.mass_kg) / (2 * math.pi)
    f_pass = run.speed_m_s / run.config.track.sleeper_spacing_m
    sel = (run.x_contact >= x_from) & (run.x_contact <= x_to)
    t = run.t[sel]
    cols = [np.ones_like(t)]
    for f in [f_body, *(k * f_pass for k in range(1, 6))]:
        cols += [np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), run.contact_force[sel], rcond=None)
    return 2 * math.hypot(coef[1], coef[2])


def window(run):
    clean = run.clean_sleepers
    ds = run.config.track.sleeper_spacing_m
    xs = run.sleeper_positions
    return xs[clean[0]] - 1.5 * ds, xs[clean[-1]] + 1.5 * ds


@pytest.mark.parametrize(("preset", "speed"), [("vtrack", 20.0), ("ballasted", 100.0)])
def test_clean_start_carries_no_car_body_bounce(preset, speed):
    cfg = load_config(preset, {"irregularity.enabled": False, "track.support_scatter": 0.0,
                               "simulation.x_start_m": "auto"})
    run = simulate_track(cfg, speed)
    assert run.x_contact[0] == pytest.approx(cfg.end_decay_length_m)
    assert run.clean_sleepers.size >= 10
    pp = body_oscillation_pp_n(run, *window(run))
    assert pp < 0.01 * cfg.vehicle.static_load_n


def test_paper_start_at_the_rail_end_bounces_and_reports_no_clean_sleeper():
    cfg = load_config("vtrack", {"irregularity.enabled": False, "track.support_scatter": 0.0})
    run = simulate_track(cfg, 20.0)
    assert run.clean_sleepers.size == 0  # the 1 s body transient outlasts the pass
    clean_cfg = cfg.with_overrides({"simulation.x_start_m": "auto"})
    x_from, x_to = window(simulate_track(clean_cfg, 20.0))
    # the check above can fail: from the rail end the bounce exceeds 1 % of the weight
    assert body_oscillation_pp_n(run, x_from, x_to) > 0.01 * cfg.vehicle.static_load_n


def test_clean_sleepers_follow_the_decay_length_and_the_settling_time():
    cfg = load_config("vtrack", {"simulation.x_start_m": "auto"})
    ds, decay = cfg.track.sleeper_spacing_m, cfg.end_decay_length_m
    t = cfg.track
    k_eq = 1 / (1 / t.rail_pad_stiffness_n_per_m + 1 / t.sleeper_pad_stiffness_n_per_m)
    beta = (k_eq / ds / (4 * cfg.rail.bending_stiffness_n_m2)) ** 0.25
    assert decay == pytest.approx(math.log(100) / beta, rel=1e-12)
    clean = clean_sleepers(cfg, 20.0)
    xs = (clean + 0.5) * ds
    assert np.all(xs - 1.5 * ds >= decay) and np.all(xs + 1.5 * ds <= t.rail_length_m - decay)
    assert (clean[0] - 1 + 0.5) * ds - 1.5 * ds < decay  # the first one that fits
    assert np.all(np.diff(clean) == 1) and clean.tolist() == list(range(7, 18))
    # an unclean start waits three car-body time constants 2 m_v / c_v at the speed
    ballasted = load_config("ballasted")
    tau = 2 * ballasted.vehicle.mass_kg / ballasted.vehicle.suspension_damping_n_s_per_m
    assert entry_clear_m(ballasted, 20.0) == pytest.approx(3 * tau * 20 / 3.6)
    assert clean_sleepers(ballasted, 200.0).size == 0


def test_auto_start_beyond_the_rail_is_a_config_error():
    from railldv.errors import ConfigError

    with pytest.raises(ConfigError, match="x_start_m"):
        load_config("vtrack", {"simulation.x_start_m": "auto", "simulation.x_end_m": 0.5})
