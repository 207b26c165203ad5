"""The LDV level while the spot is on the sleeper: closed forms for tones and white noise."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.processing.sleeper_levels import (
    band_filters,
    equivalent_bandwidth_hz,
    sleeper_window_levels,
)
from railldv.rng import generator

FS = 20_000.0
SPEED = 20.0 / 3.6
WIDTH, SPACING = 0.22, 0.6
EDGES = np.array([80.0, 111.0, 155.0, 216.0, 300.0])


def _line(n_sleepers: int):
    """Sleeper centre times (from one pitch in) and the samples' times."""
    centres = (np.arange(n_sleepers) + 2) * SPACING / SPEED
    t = np.arange(int((n_sleepers + 4) * SPACING / SPEED * FS)) / FS
    return centres, t


def test_a_tone_seen_only_on_the_sleeper_reads_its_power_there():
    # a 130 Hz tone of amplitude A_i while the spot is on sleeper i, nothing on the ballast:
    # the window's mean square is A_i^2 / 2, its mean PSD over 111-155 Hz that / the
    # band's noise bandwidth (about 44 Hz);
    # over the whole pitch it would be 0.22 / 0.6 of it (-4.4 dB)
    centres, t = _line(12)
    amp = 1e-3 * (1.0 + np.arange(12) % 4)
    x = np.zeros_like(t)
    for c, a in zip(centres, amp, strict=True):
        on = np.abs(t - c) <= WIDTH / 2 / SPEED
        x[on] = a * np.sin(2 * np.pi * 130.0 * t[on])
    levels = sleeper_window_levels(x, FS, 0.0, centres, np.full(12, SPEED), WIDTH, SPACING,
                                   EDGES)
    bandwidth = equivalent_bandwidth_hz(band_filters(FS, EDGES)[1], FS)
    assert bandwidth == pytest.approx(44.0, rel=0.2)
    expect = 10 * np.log10(amp**2 / 2 / bandwidth)
    # a 40 ms burst is wider than the band (1 / 40 ms = 25 Hz): some power falls outside
    assert levels[:, 1] == pytest.approx(expect, abs=1.5)
    # ... but the same share for every sleeper: the levels differ as the amplitudes do
    rel = levels[:, 1] - levels[0, 1]
    assert rel == pytest.approx(20 * np.log10(amp / amp[0]), abs=0.5)
    assert np.all(levels[:, [0, 2, 3]] < levels[:, [1]] - 6.0)  # the other bands see less


def test_white_noise_reads_its_psd_in_every_band():
    # white noise of one-sided PSD S = 2 sigma^2 / fs: every band's mean PSD is S
    centres, t = _line(400)
    sigma = 1e-3
    x = sigma * generator(3, "white").standard_normal(t.size)
    levels = sleeper_window_levels(x, FS, 0.0, centres, np.full(400, SPEED), WIDTH, SPACING,
                                   EDGES)
    expect = 10 * np.log10(2 * sigma**2 / FS)
    power = np.mean(10 ** (levels / 10), axis=0)  # mean over sleepers, in power
    assert 10 * np.log10(power) == pytest.approx(np.full(4, expect), abs=0.5)


def test_windows_outside_the_record_or_without_speed_are_nan():
    centres, t = _line(5)
    x = generator(4, "white").standard_normal(t.size)
    cen = centres.copy()
    cen[0] = -1.0
    speeds = np.full(5, SPEED)
    speeds[2] = np.nan
    levels = sleeper_window_levels(x, FS, 0.0, cen, speeds, WIDTH, SPACING, EDGES)
    assert np.isnan(levels[[0, 2]]).all()
    assert np.isfinite(levels[[1, 3]]).all()


def test_zero_phase_is_scipys_sosfiltfilt():
    from scipy.signal import sosfilt_zi, sosfiltfilt

    from railldv.processing.sleeper_levels import zero_phase

    x = generator(5, "white").standard_normal(3000).cumsum()
    for sos in band_filters(FS, EDGES):
        np.testing.assert_allclose(zero_phase(sos, sosfilt_zi(sos), x), sosfiltfilt(sos, x),
                                   rtol=0, atol=1e-12 * np.abs(x).max())


def test_zero_phase_kernel_is_scipys_sosfilt_to_the_last_bit():
    """The numba recursion (the separation's sosfiltfilt_odd) against scipy's own two
    sosfilt passes over the odd extension (the form zero_phase had before the kernel):
    every value identical, not just close."""
    from scipy.signal import sosfilt, sosfilt_zi

    from railldv.processing.sleeper_levels import _edge
    from railldv.separation.filters import sosfiltfilt_odd

    rng = generator(6, "bits")
    for sos in band_filters(FS / 7, EDGES):
        zi, edge = sosfilt_zi(sos), _edge(sos)
        for n in (edge + 1, 257, 3000):
            x = rng.standard_normal(n).cumsum() * 1e-3 + 0.01
            ext = np.concatenate([2 * x[0] - x[edge:0:-1], x, 2 * x[-1] - x[-2:-(edge + 2):-1]])
            y = sosfilt(sos, ext, zi=zi * ext[0])[0][::-1]
            y = sosfilt(sos, y, zi=zi * y[0])[0][::-1]
            np.testing.assert_array_equal(sosfiltfilt_odd(sos, zi, x, edge), y[edge:-edge])


def test_zero_phase_kernel_refuses_a_signal_no_longer_than_its_edge():
    from scipy.signal import sosfilt_zi

    from railldv.processing.sleeper_levels import _edge, zero_phase

    sos = band_filters(FS, EDGES)[0]
    with pytest.raises(ValueError, match="longer than the edge"):
        zero_phase(sos, sosfilt_zi(sos), np.ones(_edge(sos)))
