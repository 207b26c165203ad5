"""rail.n_modes = "auto": the modes it picks, what they resolve, and the warning of too few."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from railldv.config import load_config
from railldv.dynamics import convergence
from railldv.dynamics.convergence import (
    AUTO_FREQUENCY_MARGIN,
    ConvergenceWarning,
    auto_n_modes,
    modal_frequency_hz,
    pinned_pinned_frequency_hz,
    resolve_n_modes,
)
from railldv.dynamics.model import Supports, assemble_track, rail_modal_frequencies_rad_s
from railldv.dynamics.receptance import track_receptance
from railldv.dynamics.simulate import prepare_pass
from railldv.oracles.dynamics import flexibility_static


@pytest.mark.parametrize("preset", ["vtrack", "ballasted"])
def test_auto_is_the_fewest_modes_reaching_the_margin(preset):
    cfg = load_config(preset, {"rail.n_modes": "auto"})
    n = resolve_n_modes(cfg)
    target = AUTO_FREQUENCY_MARGIN * max(cfg.separation.f_high_hz,
                                         pinned_pinned_frequency_hz(cfg.rail, cfg.track))
    freqs = rail_modal_frequencies_rad_s(cfg.rail, cfg.track.rail_length_m, n + 1) / (2 * np.pi)
    assert freqs[n - 1] >= target > freqs[n - 2]
    assert modal_frequency_hz(cfg.rail, cfg.track, n) == pytest.approx(freqs[n - 1], rel=1e-12)
    # f_H above f_pp raises the count
    high = cfg.with_overrides({"separation.f_high_hz": 3 * pinned_pinned_frequency_hz(
        cfg.rail, cfg.track)})
    assert resolve_n_modes(high) > n
    assert {"vtrack": 75, "ballasted": 93}[preset] == n


@pytest.mark.parametrize("preset", ["vtrack", "ballasted"])
def test_auto_static_sleeper_deflection_matches_flexibility_solution(preset):
    cfg = load_config(preset, {"rail.n_modes": "auto", "track.support_scatter": 0.0})
    n = resolve_n_modes(cfg)
    track = assemble_track(cfg.rail, cfg.track, Supports.nominal(cfg.track), n_modes=n)
    ds, ns = cfg.track.sleeper_spacing_m, cfg.track.n_sleepers
    load = cfg.vehicle.static_load_n
    worst_auto, worst_paper = 0.0, 0.0
    few = assemble_track(cfg.rail, cfg.track, Supports.nominal(cfg.track), n_modes=ns)
    for x in ((ns // 2 + 0.5) * ds, (ns // 2) * ds, (ns // 2 + 0.2) * ds, 3.3 * ds):
        _, exact = flexibility_static(cfg, load, x)
        err = np.abs(track.static_deflection(load, x)[n:] - exact).max() / np.abs(exact).max()
        err_few = np.abs(few.static_deflection(load, x)[ns:] - exact).max() / np.abs(exact).max()
        worst_auto, worst_paper = max(worst_auto, err), max(worst_paper, err_few)
    assert worst_auto < 0.002
    assert worst_paper > 0.005  # one mode per bay is not converged (so the check can fail)


def test_auto_resolves_the_pinned_pinned_peak_and_one_mode_per_bay_does_not():
    cfg = load_config("vtrack", {"track.support_scatter": 0.0})
    f_pp = pinned_pinned_frequency_hz(cfg.rail, cfg.track)
    f = f_pp * np.linspace(0.8, 1.2, 401)
    mid_bay = 12 * cfg.track.sleeper_spacing_m

    def peak(config):
        h = np.abs(track_receptance(config, f, mid_bay).receptance_m_per_n[:, 0])
        return f[np.argmax(h)]

    assert peak(cfg.with_overrides({"rail.n_modes": "auto"})) == pytest.approx(f_pp, rel=0.01)
    assert abs(peak(cfg) / f_pp - 1) > 0.05  # the paper's 25 modes: no pinned-pinned peak


def test_too_few_modes_warn_once_and_auto_does_not(monkeypatch):
    monkeypatch.setattr(convergence, "_WARNED", set())
    cfg = load_config("vtrack")
    with pytest.warns(ConvergenceWarning, match=r'n_modes = 25 .*f_H = 2000 Hz.*"auto" \(75'):
        prepare_pass(cfg, 20.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        prepare_pass(cfg, 20.0)  # once per process
        prepare_pass(cfg.with_overrides({"rail.n_modes": "auto"}), 20.0)
        prepare_pass(load_config("ballasted"), 20.0)  # 62 modes resolve its f_H = 300 Hz


def test_run_reports_its_mode_count():
    from railldv import simulate_track

    cfg = load_config("vtrack", {"rail.n_modes": "auto", "simulation.x_end_m": 0.05})
    run = simulate_track(cfg, 20.0)
    assert run.n_modes == 75
    assert auto_n_modes(cfg.rail, cfg.track) == 75  # f_pp dominates f_H = 2000 Hz here


def test_auto_in_a_toml_file_and_bad_values(tmp_path):
    from railldv.errors import ConfigError

    path = tmp_path / "auto.toml"
    path.write_text('preset = "ballasted"\n[rail]\nn_modes = "auto"\n', encoding="utf-8")
    assert load_config(path).rail.n_modes == "auto"
    with pytest.raises(ConfigError, match=r"rail\.n_modes"):
        load_config("vtrack", {"rail.n_modes": "many"})
    with pytest.raises(ConfigError, match=r"rail\.n_modes"):
        load_config("vtrack", {"rail.n_modes": 0})


def test_too_coarse_a_time_step_for_the_speed_warns_once(monkeypatch):
    from railldv.dynamics.convergence import check_time_step

    monkeypatch.setattr(convergence, "_WARNED", set())
    cfg = load_config("ballasted")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_time_step(cfg, 160 / 3.6)  # 11 steps per lambda_stop = 5 mm
        check_time_step(cfg.with_overrides({"irregularity.enabled": False}), 900 / 3.6)
    with pytest.warns(ConvergenceWarning, match=r"in 3\.6 time steps.*time_step_s <= 9e-06"):
        check_time_step(cfg, 500 / 3.6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_time_step(cfg, 500 / 3.6)  # once
