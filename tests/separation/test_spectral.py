"""The in-band noise-floor subtraction (railldv.separation.spectral): its background level
against the closed form for white noise, what it may and may not change, and its effect
inside ``separate`` (the invariants, a gain on a white background, the paper's result
kept with the refinement off)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import railldv
from railldv.config import SeparationParams
from railldv.metrics import pearson_correlation
from railldv.rng import generator
from railldv.separation.spectral import noise_floor, subtract_noise_floor

sys.path.insert(0, str(Path(__file__).parent))
from _invariants import assert_separation_invariants, floor_subtracted
from _separation_signals import FS_HZ, sleeper_signal

F_HIGH = 2000.0


def _tone_in_white_noise(n, seed, sigma=1.0, amplitude=1.0, f_hz=312.5):
    t = np.arange(n) / FS_HZ
    tone = amplitude * np.sin(2 * np.pi * f_hz * t)
    return tone, tone + sigma * generator(seed, "spectral-test").standard_normal(n)


@pytest.mark.parametrize("sigma", [1e-4, 1.0, 3e3])
def test_white_noise_floor_is_n_sigma_squared(sigma):
    """For white noise of variance s^2 the unnormalised periodogram's mean per bin is
    N s^2 (Parseval); the median over (f_H, 2 f_H) / ln 2 estimates it (1 440 bins: a
    standard error of about 3 %)."""
    n = 72_000
    x = sigma * generator(1, "floor").standard_normal(n)
    assert noise_floor(x, FS_HZ, F_HIGH) == pytest.approx(n * sigma**2, rel=0.08)


def test_no_band_above_f_high_no_floor_and_no_change():
    x = generator(2, "floor").standard_normal(64)
    # fs = 4.4 kHz, 64 samples: (2, 2.2) kHz holds 2 bins, fewer than 8
    assert math.isnan(noise_floor(x, 4400.0, F_HIGH))
    assert np.array_equal(subtract_noise_floor(x, 4400.0, 0.0, F_HIGH, 0.5), x)
    assert np.array_equal(subtract_noise_floor(x, FS_HZ, 0.0, F_HIGH, 0.0), x)


def test_only_the_band_f_low_to_f_high_changes_and_the_mean_is_kept():
    _, x = _tone_in_white_noise(7200, 3)
    x = x + 5.0
    out = subtract_noise_floor(x, FS_HZ, 100.0, F_HIGH, 1.0)
    a, b = np.fft.rfft(x), np.fft.rfft(out)
    f = np.fft.rfftfreq(x.shape[0], 1 / FS_HZ)
    outside = (f < 100.0) | (f >= F_HIGH)
    assert np.allclose(a[outside], b[outside], rtol=0, atol=1e-9 * np.abs(a).max())
    assert np.all(np.abs(b[~outside]) <= np.abs(a[~outside]) * (1 + 1e-12))  # 0 <= G <= 1
    assert np.mean(out) == pytest.approx(np.mean(x), abs=1e-12)


def test_equals_the_independent_reference():
    _, x = _tone_in_white_noise(7201, 4, sigma=0.3)
    for alpha in (0.25, 0.5, 1.0):
        np.testing.assert_allclose(subtract_noise_floor(x, FS_HZ, 50.0, F_HIGH, alpha),
                                   floor_subtracted(x, FS_HZ, 50.0, F_HIGH, alpha),
                                   rtol=0, atol=1e-12)


def test_a_strong_tone_is_kept_and_the_white_background_in_band_is_removed():
    """A tone far above the background keeps its amplitude (gain 1 - alpha N / S ~ 1);
    the background between the tone's bins and f_H, where S ~ N, is cut: with alpha = 1
    its in-band power falls by at least half (the gain is 0 where the 9-bin average falls
    below N, about half the bins)."""
    n = 7200
    tone, x = _tone_in_white_noise(n, 5, sigma=0.2)
    out = subtract_noise_floor(x, FS_HZ, 0.0, F_HIGH, 1.0)
    f = np.fft.rfftfreq(n, 1 / FS_HZ)
    k = np.argmin(np.abs(f - 312.5))
    assert abs(np.fft.rfft(out)[k]) == pytest.approx(abs(np.fft.rfft(tone)[k]), rel=0.01)
    in_band = (f < F_HIGH) & (np.abs(f - 312.5) > 100)
    before = np.sum(np.abs(np.fft.rfft(x - tone)[in_band]) ** 2)
    after = np.sum(np.abs(np.fft.rfft(out - tone)[in_band]) ** 2)
    assert after < 0.5 * before
    assert pearson_correlation(out, tone) > pearson_correlation(x, tone)


def test_separate_with_the_floor_subtraction_keeps_the_invariants_and_gains():
    """On the sleeper-like signal with a white background added (its level above f_H is
    the level in band), the subtraction (alpha = 0.5 and 1) raises the vibration
    correlation over alpha = 0 (the default), and every invariant holds (x2 from the
    shrunk x1, what was removed in xi2), with dropouts too."""
    for p in (SeparationParams(robust_floor_subtraction=0.5),
              SeparationParams(robust_floor_subtraction=1.0)):
        for seed in range(3):
            vib, noise = sleeper_signal(7200, seed, "low")
            x = vib + noise + 1e-3 * generator(seed, "white").standard_normal(7200)
            on = railldv.separate(x, FS_HZ, p)
            off = railldv.separate(x, FS_HZ)
            assert_separation_invariants(x, on, FS_HZ, p)
            gain = pearson_correlation(on.vibration, vib) - pearson_correlation(off.vibration, vib)
            assert gain > 0.003, gain
            x[1000:1040] = np.nan
            assert_separation_invariants(x, railldv.separate(x, FS_HZ, p), FS_HZ, p)


def test_refinement_off_gives_the_paper_result_with_the_subtraction_on():
    x = sum(sleeper_signal(720, 6))
    on = railldv.separate(x, FS_HZ, {"robust_iterations": 0, "robust_floor_subtraction": 1.0})
    paper = railldv.separate(x, FS_HZ, {"method": "paper"})
    assert np.array_equal(on.vibration, paper.vibration)
