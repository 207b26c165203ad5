"""Validation figures (Fig. 5 style): one row per measured speed, velocities in mm/s."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
from _viz_checks import draws_into_given_axes, is_own_figure, legend_labels, line, xy

from railldv.config import load_config
from railldv.validation.options import ValidationOptions
from railldv.validation.validate import SpeedSpectra, ValidationResult
from railldv.viz.validation import (
    noise_speeds,
    plot_noise_comparison,
    plot_vibration_comparison,
    vibration_speeds,
)

FS_HZ = 10e3


def _speed(speed_kmh: float, *, vibration: bool, noise: bool) -> SpeedSpectra:
    rng = np.random.default_rng(int(speed_kmh))
    sp = SpeedSpectra(speed_kmh)
    freq = np.linspace(0.0, 5000.0, 501)
    if vibration:
        sp.vib_freq_hz = freq
        sp.vib_measured, sp.vib_simulated = 1e-5 + freq * 1e-9, np.full(freq.size, 2e-5)
        sp.vib_window_measured = 1e-3 * rng.standard_normal(300)
        sp.vib_window_simulated = 2e-3 * rng.standard_normal(300)
    if noise:
        sp.noise_freq_hz = freq
        sp.noise_measured, sp.noise_simulated = np.full(freq.size, 3e-6), np.full(freq.size, 4e-6)
        sp.noise_example_measured = 1e-4 * rng.standard_normal(200)
        sp.noise_example_simulated = 2e-4 * rng.standard_normal(200)
    return sp


@pytest.fixture
def result() -> ValidationResult:
    spectra = [_speed(8.0, vibration=True, noise=True), _speed(12.0, vibration=False, noise=True),
               _speed(16.0, vibration=True, noise=False)]
    return ValidationResult("lab", load_config("vtrack-lab"), ValidationOptions(),
                            pd.DataFrame(), spectra, fs_hz=FS_HZ)


def test_vibration_rows_are_the_speeds_with_a_trackside_measurement(result):
    assert [s.speed_kmh for s in vibration_speeds(result)] == [8.0, 16.0]
    fig = plot_vibration_comparison(result)
    is_own_figure(fig, (11, 6.4), 110)
    grid = np.array(fig.axes).reshape(2, 2)
    lo, hi = result.options.resolved_band_hz(result.config)
    for (ax_t, ax_f), sp in zip(grid, vibration_speeds(result), strict=True):
        t, v = xy(line(ax_t, "measured (trackside)"))
        np.testing.assert_allclose(t, np.arange(300) / FS_HZ)
        np.testing.assert_allclose(v, sp.vib_window_measured * 1e3)
        np.testing.assert_allclose(xy(line(ax_t, "simulated"))[1], sp.vib_window_simulated * 1e3)
        assert legend_labels(ax_t) == ["measured (trackside)", "simulated"]
        assert ax_t.get_ylabel() == "velocity [mm/s]" and ax_t.get_xlabel() == "time in window [s]"
        assert ax_f.get_xlabel() == "frequency [Hz]"  # keyed by the time panel's legend
        assert ax_t.get_title() == f"{sp.speed_kmh:.1f} km/h: sleeper velocity"
        f, asd = xy(line(ax_f, "measured"))
        keep = (sp.vib_freq_hz >= lo / 2) & (sp.vib_freq_hz <= hi * 1.5)
        np.testing.assert_allclose(f, sp.vib_freq_hz[keep])
        np.testing.assert_allclose(asd, sp.vib_measured[keep])  # m/s/√Hz, as labelled
        np.testing.assert_allclose(xy(line(ax_f, "simulated"))[1], sp.vib_simulated[keep])
        assert ax_f.get_ylabel() == "ASD [m/s/√Hz]" and ax_f.get_yscale() == "log"


def test_noise_rows_in_mm_per_s_and_mean_asd_over_the_band(result):
    assert [s.speed_kmh for s in noise_speeds(result)] == [8.0, 12.0]
    fig = plot_noise_comparison(result)
    grid = np.array(fig.axes).reshape(2, 2)
    band = result.options.noise_band_hz
    for (ax_t, ax_f), sp in zip(grid, noise_speeds(result), strict=True):
        t, v = xy(line(ax_t, "separated from measurement"))
        np.testing.assert_allclose(t, np.arange(200) / FS_HZ)
        np.testing.assert_allclose(v, sp.noise_example_measured * 1e3)
        assert ax_t.get_ylabel() == "noise [mm/s]" and len(legend_labels(ax_t)) == 2
        f, asd = xy(line(ax_f, "simulated"))
        assert f.min() >= band[0] and f.max() <= band[1]
        np.testing.assert_allclose(asd, 4e-6)
        assert ax_f.get_ylabel() == "mean ASD [m/s/√Hz]" and ax_f.get_xlabel() == "frequency [Hz]"
        assert ax_t.get_xlabel() == "time in segment [s]"


def test_nothing_measured_is_an_error_not_an_empty_figure(result):
    no_vibration = dataclasses.replace(result, spectra=[_speed(8.0, vibration=False, noise=True)])
    with pytest.raises(ValueError, match="no speed has a measured sleeper vibration"):
        plot_vibration_comparison(no_vibration)
    no_noise = dataclasses.replace(result, spectra=[_speed(8.0, vibration=True, noise=False)])
    with pytest.raises(ValueError, match="speckle noise"):
        plot_noise_comparison(no_noise)


def test_draw_into_given_axes(result):
    draws_into_given_axes(lambda **kw: plot_vibration_comparison(result, **kw), 2, 2)
    draws_into_given_axes(lambda **kw: plot_noise_comparison(result, **kw), 2, 2)
