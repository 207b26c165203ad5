"""Timoshenko rail: its pinned-pinned frequency, the continuous Timoshenko track, integrators."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _track_references import (
    beam_element,
    continuous_receptance,
    continuous_timoshenko_receptance,
    discrete_rail_receptance,
    timoshenko_element,
    timoshenko_frequency_hz,
)

from railldv.config import load_config
from railldv.dynamics.convergence import pinned_pinned_frequency_hz
from railldv.dynamics.entry import clean_sleepers
from railldv.dynamics.receptance import track_receptance
from railldv.dynamics.simulate import integrate_pass, prepare_pass
from railldv.oracles.dynamics import integrate_baseline_pass


def timoshenko(preset, **extra):
    return load_config(preset, {"track.support_scatter": 0.0, "rail.beam_theory": "timoshenko",
                                **extra})


@pytest.mark.parametrize("preset", ["vtrack", "ballasted"])
def test_pinned_pinned_frequency_is_the_timoshenko_frequency_equation(preset):
    cfg = timoshenko(preset)
    expected = timoshenko_frequency_hz(cfg.rail, math.pi / cfg.track.sleeper_spacing_m)
    assert pinned_pinned_frequency_hz(cfg.rail, cfg.track) == pytest.approx(expected, rel=1e-10)
    euler = pinned_pinned_frequency_hz(load_config(preset).rail, cfg.track)
    if preset == "ballasted":  # UIC60: shear lowers f_pp by about a quarter
        assert expected / euler == pytest.approx(0.752, abs=0.005)


def test_continuous_timoshenko_reference_tends_to_euler_bernoulli():
    cfg = load_config("ballasted", {"rail.beam_theory": "timoshenko",
                                    "rail.density_kg_per_m3": 1e-3})  # kGA -> inf, rho I -> 0
    f = np.array([30.0, 150.0, 800.0, 2000.0])
    np.testing.assert_allclose(continuous_timoshenko_receptance(cfg, f),
                               continuous_receptance(cfg, f), rtol=1e-5)


def test_point_receptance_matches_continuous_timoshenko_track():
    n_s = 101
    cfg = timoshenko("ballasted", **{"track.n_sleepers": n_s, "rail.n_modes": 3 * n_s})
    f_pp = pinned_pinned_frequency_hz(cfg.rail, cfg.track)
    # up to 0.15 f_pp: 1.0 % measured (Euler-Bernoulli: 0.4 %); near the track resonance
    # (0.2 f_pp) the discrete Timoshenko rail departs from the smeared one by 2.8 %
    f = np.linspace(20.0, 0.15 * f_pp, 30)
    x = (n_s // 2 + 0.5) * cfg.track.sleeper_spacing_m
    model = track_receptance(cfg, f, x).receptance_m_per_n[:, 0]
    closed = continuous_timoshenko_receptance(cfg, f)
    np.testing.assert_array_less(np.abs(np.abs(model) / np.abs(closed) - 1), 0.02)
    # and the shear is felt: Euler-Bernoulli is 3.5 % stiffer at 100 Hz on UIC60
    euler = cfg.with_overrides({"rail.beam_theory": "euler-bernoulli"})
    ratio = abs(track_receptance(cfg, [100.0], x).receptance_m_per_n[0, 0]) / abs(
        track_receptance(euler, [100.0], x).receptance_m_per_n[0, 0])
    assert ratio == pytest.approx(abs(continuous_timoshenko_receptance(cfg, 100.0)[0])
                                  / abs(continuous_receptance(cfg, 100.0)), rel=0.005)
    assert ratio > 1.03


def test_model_tends_to_the_euler_bernoulli_model():
    # kGA -> inf, rho I -> 0; auto modes, so that the Euler-Bernoulli model's own truncation
    # (the Timoshenko model corrects it statically) is below 0.05 %
    cfg = timoshenko("vtrack", **{"rail.density_kg_per_m3": 1e-3, "rail.n_modes": "auto"})
    f = np.array([50.0, 400.0, 2000.0, 5000.0])
    x, y = 12.5 * 0.1258, [12.5 * 0.1258, 9.0 * 0.1258]
    euler = cfg.with_overrides({"rail.beam_theory": "euler-bernoulli"})
    h_euler = track_receptance(euler, f, x, response_x_m=y).receptance_m_per_n
    np.testing.assert_allclose(track_receptance(cfg, f, x, response_x_m=y).receptance_m_per_n,
                               h_euler, rtol=0, atol=1e-3 * abs(h_euler[0, 0]))


def test_mid_bay_peak_at_the_timoshenko_pinned_pinned_frequency():
    n_s = 51
    cfg = timoshenko("ballasted", **{"track.n_sleepers": n_s, "rail.n_modes": "auto",
                                     "track.absorbing_end_sleepers": 16})
    f_pp = timoshenko_frequency_hz(cfg.rail, math.pi / cfg.track.sleeper_spacing_m)
    f = f_pp * np.linspace(0.9, 1.1, 201)
    h = np.abs(track_receptance(cfg, f, (n_s // 2) * cfg.track.sleeper_spacing_m)
               .receptance_m_per_n[:, 0])
    assert f[np.argmax(h)] == pytest.approx(f_pp, rel=0.01)


def test_integrators_agree_on_a_timoshenko_rail():
    cfg = load_config("ballasted", {"rail.beam_theory": "timoshenko", "simulation.x_end_m": 1.0,
                                    "irregularity.noise_power_dbw": -90.0})
    setup = prepare_pass(cfg, 80.0, seed=1)
    assert not np.allclose(setup.track.modal_mass, 1.0)
    base = integrate_baseline_pass(setup)
    for method in ("structured", "modal"):
        fast = integrate_pass(setup, method)
        for name in ("contact_force", "sleeper_velocity", "rail_displacement"):
            x, y = getattr(fast, name), getattr(base, name)
            assert np.nanmax(np.abs(x - y)) / np.nanmax(np.abs(y)) < 1e-9, (method, name)


def test_reference_timoshenko_element_tends_to_the_euler_bernoulli_element():
    ei, m, length = 6.4e6, 60.2, 0.3  # UIC60, half a bay
    for f in (50.0, 1500.0):
        omega = 2 * np.pi * f
        euler = beam_element(ei, m, length, omega)
        stiff_shear = timoshenko_element(ei, m, 1e14, 1e-12, length, omega)
        np.testing.assert_allclose(stiff_shear, euler, rtol=0, atol=1e-4 * np.abs(euler).max())
        # shear flexibility softens the element: its static-like diagonal drops
        soft = timoshenko_element(ei, m, 2.5e8, 7.85e3 * 3.05e-5, length, omega)
        assert abs(soft[0, 0]) < abs(euler[0, 0])


def test_reference_discrete_timoshenko_rail_peaks_at_its_pinned_pinned_frequency():
    cfg = timoshenko("ballasted")
    f_pp = timoshenko_frequency_hz(cfg.rail, math.pi / cfg.track.sleeper_spacing_m)
    f = f_pp * np.linspace(0.95, 1.05, 101)
    mid_bay = np.abs(discrete_rail_receptance(cfg, f, 201, -1, [-1])[:, 0])
    assert f[np.argmax(mid_bay)] == pytest.approx(f_pp, rel=0.005)


def test_receptance_matches_an_infinite_discrete_timoshenko_rail():
    # UIC60 on the ballasted preset; the modal Timoshenko rail against exact Timoshenko
    # elements on 301 bays (measured: 0.23 dB on the sleeper, 0.14 dB mid-bay, 0.22 dB
    # mid-bay point; the reference's mid-bay peak sits at the model's within 0.2 %)
    n_s = 101
    cfg = timoshenko("ballasted", **{"track.n_sleepers": n_s, "rail.n_modes": 3 * n_s})
    f_pp = pinned_pinned_frequency_hz(cfg.rail, cfg.track)
    f = np.geomspace(50.0, 0.9 * f_pp, 40)
    ds = cfg.track.sleeper_spacing_m
    sleeper, mid_bay = (n_s // 2 + 0.5) * ds, (n_s // 2) * ds
    reference = discrete_rail_receptance(cfg, f, 301, 0, [0, -1])
    model = track_receptance(cfg, f, sleeper, response_x_m=[sleeper, mid_bay]).receptance_m_per_n
    np.testing.assert_array_less(np.abs(20 * np.log10(np.abs(model / reference))), 0.5)
    near = f_pp * np.linspace(0.95, 1.05, 81)
    ref_peak = near[np.argmax(np.abs(discrete_rail_receptance(cfg, near, 301, -1, [-1])[:, 0]))]
    model_peak = near[np.argmax(np.abs(track_receptance(cfg, near, mid_bay)
                                       .receptance_m_per_n[:, 0]))]
    assert model_peak == pytest.approx(ref_peak, rel=0.01)


def test_absorbing_ends_hold_on_a_timoshenko_rail():
    # the shipped way to an infinite rail (51 sleepers, 16 absorbing at each end, auto
    # modes): every sleeper free of end effects within 0.5 dB of the infinite Timoshenko
    # rail over 50 Hz - 0.9 f_pp (measured 0.44 dB)
    cfg = timoshenko("ballasted", **{"track.n_sleepers": 51, "rail.n_modes": "auto",
                                     "track.absorbing_end_sleepers": 16,
                                     "simulation.x_start_m": "auto"})
    f_pp = pinned_pinned_frequency_hz(cfg.rail, cfg.track)
    f = np.geomspace(50.0, 0.9 * f_pp, 40)
    infinite = discrete_rail_receptance(cfg, f, 301, 0, [0])[:, 0]
    ds = cfg.track.sleeper_spacing_m
    clean = clean_sleepers(cfg, 20.0)
    assert clean.size >= 10
    for i in clean[:: max(1, clean.size // 5)]:
        h = track_receptance(cfg, f, (i + 0.5) * ds).receptance_m_per_n[:, 0]
        assert np.abs(20 * np.log10(np.abs(h / infinite))).max() < 0.5, i
