"""The optional empirical Wiener filter (railldv.separation.wiener): its gain against the
closed forms (a pilot equal to the signal keeps it, a zero pilot empties the band, an
exact pilot of a tone in white noise removes the noise), an independent reference of
one pass and of the passes' window adaptation, and its effect inside ``separate``."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import railldv
from railldv.config import SeparationParams
from railldv.metrics import pearson_correlation
from railldv.rng import generator
from railldv.separation import robust, wiener
from railldv.separation.filters import butterworth, pad_length, sosfiltfilt_odd
from railldv.separation.spectral import bins

sys.path.insert(0, str(Path(__file__).parent))
from _invariants import (
    assert_separation_invariants,
    pilot_lengths,
    spectral_line_bins,
    wiener_filtered,
    wiener_passes,
)
from _separation_signals import FS_HZ, sleeper_signal

F_LOW, F_HIGH = 50.0, 2000.0


def _one_pass(x, pilot, f_low=F_LOW, lines=False):
    """One pass of the gain; ``lines``: with x's spectral lines kept (as the kernel)."""
    _, _, g0, g1 = bins(x.shape[0], FS_HZ, f_low, F_HIGH)
    spectrum = np.fft.rfft(x)
    kept = (wiener.spectral_lines(spectrum, g0, g1) if lines
            else np.zeros(max(g1 - g0, 0), dtype=bool))
    return wiener.pilot_filtered(spectrum, pilot, g0, g1, kept)


def _tone_in_white_noise(n, seed, f_hz=312.5):
    tone = np.sin(2 * np.pi * f_hz * np.arange(n) / FS_HZ)
    return tone, tone + generator(seed, "wiener-test").standard_normal(n)


def test_pilot_lengths_are_the_votes_then_three_and_four_periods():
    got = wiener.pilot_windows(FS_HZ, F_HIGH)
    assert list(got) == pilot_lengths(FS_HZ, F_HIGH) == [25, 37, 51, 77, 101, 151, 201]
    assert np.array_equal(got[:5], robust.candidate_windows(FS_HZ, F_HIGH))


def test_a_pilot_equal_to_the_signal_keeps_it():
    """S_r = 0: G = 1 at every bin."""
    _, x = _tone_in_white_noise(1440, 1)
    assert np.allclose(_one_pass(x, x), x, rtol=0, atol=1e-12)


def test_a_zero_pilot_empties_the_band_and_keeps_the_rest():
    """S_p = 0: G = 0 in [f_L, f_H); the coefficients outside it (the mean too) are kept."""
    _, x = _tone_in_white_noise(1440, 2)
    x = x + 3.0
    out = _one_pass(x, np.zeros_like(x))
    a, b = np.fft.rfft(x), np.fft.rfft(out)
    f = np.fft.rfftfreq(x.shape[0], 1 / FS_HZ)
    inside = (f >= F_LOW) & (f < F_HIGH)
    assert np.allclose(b[inside], 0, atol=1e-9)
    assert np.allclose(a[~inside], b[~inside], rtol=0, atol=1e-9)


def test_gain_between_zero_and_one_and_only_in_band():
    _, x = _tone_in_white_noise(7200, 3)
    pilot = robust.running_median(x, 51)
    out = _one_pass(x, pilot)
    a, b = np.fft.rfft(x), np.fft.rfft(out)
    f = np.fft.rfftfreq(x.shape[0], 1 / FS_HZ)
    inside = (f >= F_LOW) & (f < F_HIGH)
    assert np.allclose(a[~inside], b[~inside], rtol=0, atol=1e-9 * np.abs(a).max())
    assert np.all(np.abs(b[inside]) <= np.abs(a[inside]) * (1 + 1e-12))
    assert np.abs(b[inside]).sum() < 0.9 * np.abs(a[inside]).sum()  # it does shrink


def test_an_exact_pilot_of_a_tone_in_white_noise_removes_the_noise():
    """Pilot = a tone on bin 25: S_p is the tone's line spread over 9 bins by the average
    (there, tone power / 9 = 1.4e6 against the noise's N sigma^2 = 7 200: G = 1 to 0.5 %),
    0 elsewhere (G = 0): of the white noise's in-band bins 1-144 (bin 0 is kept; bin 144
    is 2 kHz less a rounding) 9 are left, a share 9 / 144 = 0.063 of its in-band power (a
    chi-square share: within 0.03-0.11)."""
    n = 7200
    tone = np.sin(2 * np.pi * 25 * np.arange(n) / n)
    noise = generator(4, "wiener-test").standard_normal(n)
    out = _one_pass(tone + noise, tone, f_low=0.0)
    _, _, g0, g1 = bins(n, FS_HZ, 0.0, F_HIGH)
    left = np.abs(np.fft.rfft(out - tone)[g0:g1]) ** 2
    before = np.abs(np.fft.rfft(noise)[g0:g1]) ** 2
    assert (g0, g1) == (1, 145)
    assert 0.03 < left.sum() / before.sum() < 0.11
    kept = np.arange(21, 30) - g0  # the line's 9 bins keep their noise (its own bin
    neighbours = np.delete(kept, 4)  # also keeps 0.5 % of the tone, large beside it)
    assert np.allclose(left[neighbours], before[neighbours], rtol=0.02)
    assert np.allclose(np.delete(left, kept), 0, atol=1e-12 * before.max())


def test_spectral_lines_are_kept_and_the_background_is_not():
    """A zero pilot with x's lines kept: two tones on bins 25 and 90 (amplitude 1, white
    noise of sigma 1: 9-bin average about 1.4e6 / 9 + 7 200 at the line against a background
    of 7 200) keep their 9 bins each; every other in-band bin is emptied. A white-noise
    segment alone has no line: its 9-bin average exceeds 3 times its mean nowhere
    (chi-square with 18 degrees of freedom)."""
    n = 7200
    t = np.arange(n)
    tones = np.sin(2 * np.pi * 25 * t / n) + np.sin(2 * np.pi * 90 * t / n)
    noise = generator(9, "wiener-lines").standard_normal(n)
    _, _, g0, g1 = bins(n, FS_HZ, 0.0, F_HIGH)
    lines = wiener.spectral_lines(np.fft.rfft(tones + noise), g0, g1)
    expected = np.zeros(g1 - g0, dtype=bool)
    for centre in (25, 90):
        expected[centre - 4 - g0 : centre + 5 - g0] = True
    assert np.array_equal(lines, expected)
    assert not wiener.spectral_lines(np.fft.rfft(noise), g0, g1).any()
    out = _one_pass(tones + noise, np.zeros(n), f_low=0.0, lines=True)
    b = np.fft.rfft(out)[g0:g1]
    a = np.fft.rfft(tones + noise)[g0:g1]
    assert np.allclose(b[lines], a[lines]) and np.allclose(b[~lines], 0, atol=1e-9)


@settings(max_examples=80, deadline=None)
@given(st.integers(40, 2000), st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.integers(0, 2**32 - 1))
@example(60, 0.0, 1.0, 1)  # each of these two fails a background window shifted by +-1 bin
@example(200, 0.0, 0.5, 1)  # or clamped at bin 0 or 2 instead of 1 (checked)
def test_spectral_lines_equal_the_reference_for_any_band(n, lo, hi, seed):
    """Every in-band bin's line decision against the independent reference (SciPy's
    running median over bins 1..m-1), for bands starting at bin 0-2 (the clamp at bin 1),
    ending at the Nyquist bin (the clamp at m - 1) and spectra shorter than the 65-bin
    window, with a few planted lines among exponential bins."""
    rng = generator(seed, "wiener-lines-any")
    m = n // 2 + 1
    g0 = int(lo * m)
    g1 = min(m, g0 + 1 + int(hi * m))
    spectrum = (rng.standard_normal(m) + 1j * rng.standard_normal(m))
    spectrum[rng.integers(1, m, 3)] *= 30.0
    got = wiener.spectral_lines(spectrum, g0, g1)
    expected = spectral_line_bins(spectrum)[g0:g1]
    assert got.shape == expected.shape
    assert np.array_equal(got[g0 == 0:], expected[g0 == 0:])  # bin 0 is never filtered


@pytest.mark.parametrize("window", [25, 101, 201])
def test_one_pass_equals_the_independent_reference(window):
    vib, noise = sleeper_signal(1440, 5, "low")
    x = (vib + noise) / np.max(np.abs(vib + noise))
    pilot = robust.running_median(x, window)
    for lines in (False, True):
        expected = wiener_filtered(x, x, FS_HZ, F_LOW, F_HIGH, window, lines=lines)
        assert np.allclose(_one_pass(x, pilot, lines=lines), expected, rtol=0, atol=1e-12)


def test_passes_readapt_the_window_on_the_last_output_and_stop_when_it_repeats():
    """The kernel against the passes written out with the references (the window rule
    transcribed from robust._adapted_window's docstring): pass k > 1 takes the length
    adapted on the low-pass of pass k-1. The pilot comes from ``filled``, not from x."""
    vib, noise = sleeper_signal(2880, 6, "low")
    x = (vib + noise) / np.max(np.abs(vib + noise))
    filled = x + 0.05 * generator(6, "wiener-filled").standard_normal(x.shape[0])
    low, low_zi = butterworth(4, F_HIGH, FS_HZ, "lowpass")
    pad = pad_length(x.shape[0], F_HIGH, FS_HZ)
    windows = wiener.pilot_windows(FS_HZ, F_HIGH)
    _, _, g0, g1 = bins(x.shape[0], FS_HZ, F_LOW, F_HIGH)
    for passes in (1, 2, 6):
        got, low_got = wiener.wiener_kernel(x, filled, robust.running_median(filled, 25), 25,
                                            windows, low, low_zi, pad, passes, g0, g1)
        p = SeparationParams(robust_wiener_passes=passes, f_low_hz=F_LOW)
        expected, used = wiener_passes(x, filled, FS_HZ, p, 25)
        assert np.allclose(got, expected, rtol=0, atol=1e-12), (passes, used)
        # the low-pass handed to Step 3: the output's, or none where the passes ran out
        stopped = len(used) < passes
        assert low_got.shape[0] == (x.shape[0] if stopped else 0), (passes, used)
        if stopped:
            assert np.array_equal(low_got, sosfiltfilt_odd(low, low_zi, got, pad))
    assert len(used) > 1  # the window did move on this signal


def test_separate_runs_the_passes_from_the_votes_window_up_to_four_periods():
    """End to end, on a track-model segment at 2 km/h (vtrack; 7 200 samples at
    99 999.99... Hz: pilot lengths 25, 35, 51, 75, 101, 151, 201): the vote's window (75),
    then the passes' lengths 101, 151, 201, and the vibration Step 3's band-pass (here
    f_L = 0, a third-order low-pass) of the last pass, from the references."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ldv = railldv.simulate_ldv_signal("vtrack", 2, sleeper=10, seed=0)
    p = SeparationParams(robust_wiener_passes=6, filter_order=3)
    sep = railldv.separate(ldv.signal, ldv.fs_hz, p)
    scale = float(np.max(np.abs(ldv.signal)))
    xs = ldv.signal / scale
    x1 = np.asarray(sep.imputed) / scale  # x1 after the votes (the filter changes x2 only)
    from railldv.separation import arima
    from railldv.separation.spikes import label_spikes
    paper_x1 = arima.impute_numba(xs, label_spikes(xs, 25.0), 20, 1, 1)[0]
    window = robust.refine_with_window(xs, paper_x1, ldv.fs_hz, 2000.0, 3, 3.0,
                                       p.robust_iterations, 6.0)[2]
    shrunk, used = wiener_passes(x1, xs, ldv.fs_hz, p, window)
    assert used == [75, 101, 151, 201]
    low, low_zi = butterworth(3, 2000.0, ldv.fs_hz, "lowpass")
    expected = sosfiltfilt_odd(low, low_zi, shrunk, pad_length(xs.shape[0], 2000.0, ldv.fs_hz))
    assert np.allclose(np.asarray(sep.vibration) / scale, expected, rtol=0, atol=1e-9)


def test_the_smoothing_is_clamped_at_the_nyquist_end():
    """f_H within 4 bins of the Nyquist frequency (fs 4.4 kHz, 720 samples: 6.1 Hz bins,
    f_H = 2 190 Hz): the 9-bin average repeats the last bin, as the reference's edge
    padding does."""
    vib, noise = sleeper_signal(720, 5, "low")
    x = (vib + noise) / np.max(np.abs(vib + noise))
    pilot = robust.running_median(x, 5)
    _, _, g0, g1 = bins(720, 4400.0, 0.0, 2190.0)
    assert g1 + 4 > 360  # the average reaches past the last bin
    spectrum = np.fft.rfft(x)
    got = wiener.pilot_filtered(spectrum, pilot, g0, g1, wiener.spectral_lines(spectrum, g0, g1))
    expected = wiener_filtered(x, x, 4400.0, 0.0, 2190.0, 5)
    assert np.allclose(got, expected, rtol=0, atol=1e-12)


def test_on_by_default_and_the_paper_result_without_the_refinement():
    assert SeparationParams().robust_wiener_passes == 6
    vib, noise = sleeper_signal(1440, 7, "low")
    x = vib + noise
    on = railldv.separate(x, FS_HZ, {"robust_iterations": 0, "robust_wiener_passes": 6})
    paper = railldv.separate(x, FS_HZ, {"method": "paper"})
    assert np.array_equal(on.vibration, paper.vibration)
    assert np.array_equal(on.noise, paper.noise)


@pytest.mark.parametrize("seed", [0, 1])
def test_separate_with_the_wiener_filter_keeps_the_invariants(seed):
    vib, noise = sleeper_signal(1440, 8 + seed, "high")
    x = vib + noise
    x[200:205] = np.nan  # a dropout: the step-by-step path, x0 filled by x1
    for p in (SeparationParams(robust_wiener_passes=6),
              SeparationParams(robust_wiener_passes=2, robust_floor_subtraction=0.5,
                               f_low_hz=80.0)):
        sep = railldv.separate(x, FS_HZ, p)
        assert_separation_invariants(x, sep, FS_HZ, p)
        off = railldv.separate(x, FS_HZ, p.model_copy(update={"robust_wiener_passes": 0}))
        assert not np.array_equal(sep.vibration, off.vibration)  # the filter ran


def test_it_gains_at_low_speed_on_a_track_model_outside_the_benchmark():
    """The vtrack simulator at 2 km/h (not one of the benchmark's sources): slow speckle,
    vibration below a few hundred hertz; the Wiener filter raises the correlation
    (measured: 0.910 -> 0.933 mean over 8 sleepers and seeds)."""
    gains = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the paper's rail mode count, reported once
        for sleeper, seed in ((10, 0), (11, 0), (12, 1), (13, 1)):
            ldv = railldv.simulate_ldv_signal("vtrack", 2, sleeper=sleeper, seed=seed)
            on = railldv.separate(ldv.signal, ldv.fs_hz)  # the default: 6 passes
            off = railldv.separate(ldv.signal, ldv.fs_hz, {"robust_wiener_passes": 0})
            gains.append(pearson_correlation(on.vibration, ldv.vibration)
                         - pearson_correlation(off.vibration, ldv.vibration))
    assert np.mean(gains) > 0.01, gains


def test_it_runs_only_where_the_votes_window_grew_past_half_a_period():
    """Segments whose vote kept the shortest window (25 samples) are left as the method
    without the filter gives them, bit for bit; those whose window grew (37 or 51 samples
    at 100 kHz, 75 at the track model's 99 999.99... Hz) are filtered."""
    from railldv.bench.separation import sleeper_like_segment
    from railldv.separation import arima
    from railldv.separation.spikes import label_spikes

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ldv = railldv.simulate_ldv_signal("vtrack", 2, sleeper=10, seed=0)
    cases = [(sum(sleeper_like_segment(720, s)), FS_HZ) for s in (0, 1, 2)]
    cases.append((ldv.signal, ldv.fs_hz))
    for (x, fs), vote_window in zip(cases, (25, 51, 37, 75), strict=True):
        xs = x / np.max(np.abs(x))
        x1 = arima.impute_numba(xs, label_spikes(xs, 25.0), 20, 1, 1)[0]
        iterations = SeparationParams().robust_iterations
        assert robust.refine_with_window(xs, x1, fs, 2000.0, 4, 3.0, iterations,
                                         6.0)[2] == vote_window
        on = railldv.separate(x, fs)  # the default: 6 passes
        off = railldv.separate(x, fs, {"robust_wiener_passes": 0})
        assert np.array_equal(on.vibration, off.vibration) is (vote_window == 25)
        assert np.array_equal(on.imputed, off.imputed)  # x1 itself is never changed
