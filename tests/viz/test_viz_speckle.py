"""plot_speckle_noise: noise in mm/s over ms, amplitude spectrum over kHz, RMS in the title."""

from __future__ import annotations

import numpy as np
from _viz_checks import draws_into_given_axes, is_own_figure, xy

from railldv.viz.speckle import amplitude_spectrum, plot_speckle_noise

FS_HZ = 100e3


def _noise() -> np.ndarray:
    rng = np.random.default_rng(4)
    t = np.arange(10_000) / FS_HZ
    return 2e-3 * np.sin(2 * np.pi * 1e3 * t) + 1e-4 * rng.standard_normal(t.size)


def test_spectrum_amplitude_is_the_sine_amplitude():
    t = np.arange(10_000) / FS_HZ
    freq, amp = amplitude_spectrum(2e-3 * np.sin(2 * np.pi * 1e3 * t), FS_HZ)
    assert freq[np.argmax(amp)] == 1e3
    assert abs(amp.max() / 2e-3 - 1) < 1e-3  # Hann coherent gain corrected


def test_noise_and_spectrum_in_the_stated_units():
    noise = _noise()
    fig = plot_speckle_noise(noise, FS_HZ, 10.0)
    is_own_figure(fig, (9, 6.5), 120)
    ax_t, ax_f = fig.axes
    t_ms, v = xy(ax_t.get_lines()[0])
    np.testing.assert_allclose(t_ms, np.arange(noise.size) / FS_HZ * 1e3)
    np.testing.assert_allclose(v, noise * 1e3)
    f_khz, a = xy(ax_f.get_lines()[0])
    freq, amp = amplitude_spectrum(noise, FS_HZ)
    np.testing.assert_allclose(f_khz, freq[1:] / 1e3)
    np.testing.assert_allclose(a, amp[1:] * 1e3)
    assert abs(a.max() - 2.0) < 0.01  # the 2 mm/s sine
    assert ax_f.get_yscale() == "log" and ax_f.get_xlim() == (0, 50)
    assert (ax_t.get_xlabel(), ax_t.get_ylabel()) == ("time [ms]", "speckle noise [mm/s]")
    assert (ax_f.get_xlabel(), ax_f.get_ylabel()) == ("frequency [kHz]", "amplitude [mm/s]")
    rms_mm_s = np.sqrt(np.mean(noise**2)) * 1e3
    assert ax_t.get_title() == f"simulated speckle noise at 10 km/h (RMS {rms_mm_s:.3g} mm/s)"


def test_draws_into_given_axes():
    noise = _noise()
    draws_into_given_axes(lambda **kw: plot_speckle_noise(noise, FS_HZ, 10.0, **kw), 2, 1)
