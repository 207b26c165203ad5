"""Configuration: presets equal the paper's tables; bad values are rejected by name."""

from __future__ import annotations

import math
import tomllib

import pytest

import railldv
from railldv.config import load_config, parse_override
from railldv.errors import ConfigError

A1_FIELDS = {
    "m_v": ("vehicle", "mass_kg"),
    "k_v": ("vehicle", "suspension_stiffness_n_per_m"),
    "c_v": ("vehicle", "suspension_damping_n_s_per_m"),
    "m_w": ("vehicle", "wheel_mass_kg"),
    "r_w": ("vehicle", "wheel_radius_m"),
    "m_r": ("rail", "mass_per_length_kg_per_m"),
    "I": ("rail", "second_moment_of_area_m4"),
    "n_m": ("rail", "n_modes"),
    "E": ("rail", "elastic_modulus_pa"),
    "k_r": ("track", "rail_pad_stiffness_n_per_m"),
    "c_r": ("track", "rail_pad_damping_n_s_per_m"),
    "n_s": ("track", "n_sleepers"),
    "m_s": ("track", "sleeper_mass_kg"),
    "d": ("track", "sleeper_width_m"),
    "d_s": ("track", "sleeper_spacing_m"),
    "k_s": ("track", "sleeper_pad_stiffness_n_per_m"),
    "c_s": ("track", "sleeper_pad_damping_n_s_per_m"),
    "P_r": ("irregularity", "noise_power_dbw"),
    "lambda_pass": ("irregularity", "passband_wavelength_m"),
    "lambda_stop": ("irregularity", "stopband_wavelength_m"),
    "h_stop": ("irregularity", "stopband_attenuation_db"),
    "dx": ("ldv", "laser_wheel_offset_m"),
    "dt": ("simulation", "time_step_s"),
    "gamma": ("simulation", "newmark_gamma"),
    "beta": ("simulation", "newmark_beta"),
}
B1_FIELDS = {
    "lambda": "wavelength_m",
    "w": "spot_diameter_m",
    "A": "detector_speckles",
    "R": "distance_m",
    "m": "grid_along",
    "n": "grid_across",
    "f_C": "cutoff_hz",
}


def test_vtrack_is_table_a1(table_a1):
    cfg = load_config("vtrack")
    assert set(table_a1["symbol"]) == set(A1_FIELDS)
    for symbol, value in zip(table_a1["symbol"], table_a1["value"], strict=True):
        section, key = A1_FIELDS[symbol]
        assert getattr(getattr(cfg, section), key) == pytest.approx(float(value), rel=1e-12), symbol


def test_vtrack_is_table_b1(table_b1):
    cfg = load_config("vtrack")
    for symbol, value in zip(table_b1["symbol"], table_b1["value"], strict=True):
        assert getattr(cfg.speckle, B1_FIELDS[symbol]) == pytest.approx(float(value)), symbol


def test_paper_defaults_and_derived_quantities():
    cfg = railldv.load_config()
    assert cfg.preset == "vtrack"
    assert cfg.track.support_scatter == 0.05
    assert cfg.irregularity.enabled is True
    sep = cfg.separation
    assert (sep.spike_percent, sep.ar_order, sep.diff_order, sep.ma_order) == (25, 20, 1, 1)
    assert (sep.f_low_hz, sep.f_high_hz) == (0.0, 2000.0)
    assert cfg.track.rail_length_m == pytest.approx(25 * 0.1258)
    assert cfg.x_end_m == pytest.approx(cfg.track.rail_length_m)
    # G = 4.57 r_w^-0.149 1e-8 (Eq. 5)
    assert cfg.vehicle.hertz_coefficient == pytest.approx(4.57e-8 * 0.065**-0.149)
    assert cfg.vehicle.static_load_n == pytest.approx(90 * 9.81)
    # l_C = lambda R / (pi w) (Eq. B.6), tau_C (Eq. B.9)
    lc = 1550e-9 * 2.7 / (math.pi * 0.19e-3)
    assert cfg.speckle.speckle_size_m == pytest.approx(lc)
    v = 10 / 3.6
    assert cfg.speckle.correlation_time_s(v) == pytest.approx(
        (1 / (0.19e-3) ** 2 + 1 / lc**2) ** -0.5 / v
    )


def test_field_and_lab_presets():
    lab = load_config("vtrack-lab")
    assert (lab.separation.f_low_hz, lab.separation.f_high_hz) == (50.0, 1500.0)
    assert lab.track == load_config("vtrack").track
    field = load_config("ballasted")
    assert field.track.sleeper_spacing_m == 0.6
    assert (field.separation.f_low_hz, field.separation.f_high_hz) == (80.0, 300.0)


@pytest.mark.parametrize("name", ["vtrack", "vtrack-lab", "ballasted"])
def test_toml_round_trip(name, tmp_path):
    cfg = load_config(name)
    path = tmp_path / "resolved.toml"
    path.write_text(cfg.to_toml())
    assert load_config(path) == cfg
    assert tomllib.loads(cfg.to_toml())["preset"] == name


def test_user_file_overrides_only_listed_keys(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(
        'preset = "vtrack"\n[track]\nsupport_scatter = 0.0\n[irregularity]\nenabled = false\n'
    )
    cfg = load_config(path)
    base = load_config("vtrack")
    assert cfg.track.support_scatter == 0.0
    assert cfg.irregularity.enabled is False
    assert cfg.track.rail_pad_stiffness_n_per_m == base.track.rail_pad_stiffness_n_per_m
    assert cfg.vehicle == base.vehicle


@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("vehicle.mass_kg", -1.0, "vehicle.mass_kg"),
        ("track.sleeper_spacing_m", 0.0, "track.sleeper_spacing_m"),
        ("track.sleeper_width_m", 0.2, "sleeper_width_m"),
        ("track.n_sleepers", 0, "track.n_sleepers"),
        ("rail.n_modes", 0, "rail.n_modes"),
        ("track.support_scatter", -0.1, "track.support_scatter"),
        ("irregularity.stopband_wavelength_m", 0.02, "stopband_wavelength_m"),
        ("irregularity.grid_spacing_m", 0.001, "grid_spacing_m"),
        ("simulation.time_step_s", 0.0, "simulation.time_step_s"),
        ("simulation.x_end_m", 100.0, "x_end_m"),
        ("separation.f_low_hz", 3000.0, "f_low_hz"),
        ("separation.spike_percent", 100.0, "separation.spike_percent"),
        ("separation.arima_backend", "magic", "separation.arima_backend"),
        ("speckle.grid_along", 0, "speckle.grid_along"),
        ("vehicle.mass_kg", "heavy", "vehicle.mass_kg"),
    ],
)
def test_invalid_values_name_the_key(key, value, needle):
    with pytest.raises(ConfigError, match=needle):
        load_config("vtrack", overrides={key: value})


def test_unknown_keys_and_sources(tmp_path):
    with pytest.raises(ConfigError, match=r"track\.bogus: unknown key"):
        load_config("vtrack", overrides={"track.bogus": 1})
    bad = tmp_path / "bad.toml"
    bad.write_text("[nosection]\nx = 1\n")
    with pytest.raises(ConfigError, match="nosection: unknown key"):
        load_config(bad)
    bad.write_text("this is = = not toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)
    bad.write_text('preset = "nope"\n')
    with pytest.raises(ConfigError, match="unknown preset 'nope'"):
        load_config(bad)
    with pytest.raises(ConfigError, match="no such preset or file"):
        load_config(tmp_path / "missing.toml")


def test_models_are_frozen():
    cfg = load_config()
    with pytest.raises(Exception, match="frozen"):
        cfg.track.n_sleepers = 3  # type: ignore[misc]


def test_parse_override():
    assert parse_override("track.support_scatter=0") == ("track.support_scatter", 0)
    assert parse_override("irregularity.enabled=false") == ("irregularity.enabled", False)
    assert parse_override("separation.arima_backend=statsmodels") == (
        "separation.arima_backend",
        "statsmodels",
    )
    with pytest.raises(ConfigError):
        parse_override("novalue")
