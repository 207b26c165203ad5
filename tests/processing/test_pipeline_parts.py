"""Pieces of the pipeline: FFT integration, the x1 spectrum and its peak, processing options."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railldv.config import load_config
from railldv.errors import ConfigError
from railldv.processing.integrate import (
    WindowedIntegrator,
    highpass_magnitude,
    integrate_acceleration,
)
from railldv.processing.options import (
    config_part,
    resolve_options,
    run_config_toml,
    split_overrides,
)
from railldv.processing.spectrum import (
    dominant_frequency,
    segment_power,
    spectrum_frequencies,
    weighted_amplitude,
)

FS = 100e3


def test_integration_recovers_sine_velocity_despite_offset_and_drift():
    t = np.arange(200_000) / FS
    w = 2 * np.pi * 135.0
    velocity = 1.5e-3 * np.sin(w * t + 0.4)
    # The accelerometer adds an offset and a slow drift: integrated naively they grow
    # into a ramp and a parabola; the detrend and the high-pass must remove them.
    acc = 1.5e-3 * w * np.cos(w * t + 0.4) + 0.05 + 0.02 * t
    out = integrate_acceleration(acc, FS, 20.0)
    margin = math.ceil(3 * FS / 20.0)
    inner = slice(margin, -margin)
    err = np.max(np.abs(out[inner] - velocity[inner]))
    assert err < 1e-3 * 1.5e-3  # 0.1 % of the amplitude


def test_integration_attenuates_below_cutoff_as_the_butterworth_magnitude():
    t = np.arange(400_000) / FS
    f_low, f_c = 8.0, 20.0
    acc = np.cos(2 * np.pi * f_low * t) * 2 * np.pi * f_low  # velocity sin(...) of amplitude 1
    out = integrate_acceleration(acc, FS, f_c, order=4)
    inner = out[100_000:300_000]
    amplitude = np.sqrt(2 * np.mean(inner**2))
    assert amplitude == pytest.approx(highpass_magnitude(np.array([f_low]), f_c, 4)[0],
                                      rel=0.02)


def test_windowed_integration_matches_direct_and_does_not_depend_on_the_request():
    rng = np.random.default_rng(4)
    n = 300_000
    t = np.arange(n) / FS
    acc = np.column_stack([np.cos(2 * np.pi * 90 * t), np.cos(2 * np.pi * 90 * t)]) * 0.3
    acc += 0.01 * rng.standard_normal((n, 2))
    integrator = WindowedIntegrator(lambda a, b: acc[a:b], n, FS, 20.0, window=1 << 15)
    whole = integrator.velocity(0, n)
    direct = integrate_acceleration(acc.mean(axis=1), FS, 20.0)
    inner = slice(20_000, -20_000)
    scale = np.max(np.abs(direct))
    assert np.max(np.abs(whole[inner] - direct[inner])) < 2e-3 * scale
    # Any sub-range is the same samples as the whole request, bit for bit (block invariance).
    fresh = WindowedIntegrator(lambda a, b: acc[a:b], n, FS, 20.0, window=1 << 15)
    for lo, hi in ((12_345, 12_400), (32_700, 33_000), (250_000, 299_999)):
        np.testing.assert_array_equal(fresh.velocity(lo, hi), whole[lo:hi])


def test_segment_power_is_the_windowed_dft_on_the_grid():
    rng = np.random.default_rng(1)
    n, f_max, m = 3001, 600.0, 97
    x = rng.standard_normal((2, n))
    power = segment_power(x, FS, f_max, m)
    freq = spectrum_frequencies(f_max, m)
    k = np.arange(n) - (n - 1) / 2
    window = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)
    for row in range(2):
        detrended = x[row] - x[row].mean() - (x[row] @ k) / (k @ k) * k
        dft = (detrended * window) @ np.exp(-2j * np.pi * np.outer(np.arange(n) / FS, freq))
        np.testing.assert_allclose(power[row], (2 * np.abs(dft) / window.sum()) ** 2,
                                   rtol=1e-8, atol=1e-12 * power[row].max())


def test_sine_amplitude_and_dominant_frequency():
    n = 4000  # 40 ms: a sleeper at 20 km/h
    t = np.arange(n) / FS
    f0, amplitude = 173.3, 2e-3
    rng = np.random.default_rng(2)
    x = amplitude * np.sin(2 * np.pi * f0 * t + 0.7) + 1e-4 * rng.standard_normal(n)
    freq = spectrum_frequencies(600.0, 121)  # 5 Hz grid
    spectrum = weighted_amplitude(segment_power(x, FS, 600.0, 121), np.ones(1))
    peak = dominant_frequency(freq, spectrum, 80.0, 300.0)
    assert abs(peak - f0) < 1.0  # a fifth of the grid step
    assert spectrum.max() == pytest.approx(amplitude, rel=0.05)  # Hann on a 5 Hz grid


def test_no_peak_in_band_gives_nan():
    freq = spectrum_frequencies(600.0, 121)
    falling = 1.0 / (1.0 + freq)
    assert math.isnan(dominant_frequency(freq, falling, 80.0, 300.0))


def test_run_key_and_options():
    cfg = load_config("ballasted")
    base = resolve_options(None)
    key = run_config_toml(cfg, base)
    assert run_config_toml(cfg, resolve_options(None, block_sleepers=7)) == key
    assert run_config_toml(cfg, resolve_options(None, weighting="centre")) != key
    assert run_config_toml(cfg.with_overrides({"separation.f_high_hz": 350.0}), base) != key
    # The configuration part of the key loads back to the same configuration.
    import tomllib

    from railldv.config import RailLdvConfig

    assert RailLdvConfig.model_validate(tomllib.loads(config_part(key))) == cfg
    assert split_overrides({"process.weighting": "centre", "separation.f_low_hz": 60.0}) == (
        {"separation.f_low_hz": 60.0}, {"weighting": "centre"})
    with pytest.raises(ConfigError, match=r"process\.n_offsets"):
        resolve_options({"n_offsets": 4})
    with pytest.raises(ConfigError, match=r"process\.colour: unknown key"):
        resolve_options({"colour": "red"})
    with pytest.raises(ConfigError, match=r"process\.weighting"):
        resolve_options(None, weighting="uniform")
