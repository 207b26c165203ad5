"""Camera-free sleeper detection (processing.passages) and the scattering it rests on."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from railldv.config import load_config
from railldv.errors import InputSignalError
from railldv.processing.agreement import compare_passages
from railldv.processing.passage_kernels import (
    best_pitch_frequency,
    frame_features,
    local_maxima,
    median_in_place,
    track_beats,
)
from railldv.processing.passages import (
    find_passages,
    smoothed_speeds_m_s,
)
from railldv.recording import Channel
from railldv.rng import generator
from railldv.speckle.surface import SurfaceScattering, fading, on_sleeper, surface_signal
from railldv.synthetic.simple import SimpleFieldSpec, simple_field_recording

SPACING, WIDTH = 0.6, 0.22


def _recording(lo: float, hi: float, seed: int, n: int = 36, **kw):
    spec = SimpleFieldSpec(n_sleepers=n, speed_min_kmh=lo, speed_max_kmh=hi, seed=seed,
                           noise_bins=1 if lo == hi else 3, noise_bank_pitches=3,
                           body_vibration=False, scattering=SurfaceScattering(),
                           camera=False, recording_id=f"cf-{lo:g}-{hi:g}-{seed}", **kw)
    return simple_field_recording(spec)


@pytest.fixture(scope="module")
def constant():
    return _recording(25.0, 25.0, seed=41)


@pytest.fixture(scope="module")
def varying():
    return _recording(6.0, 28.0, seed=42, n=48)


def _accuracy(rec, level: bool):
    found = find_passages(rec.ldv_velocity, SPACING, WIDTH,
                          signal_level=rec.signal_level if level else None)
    truth_t = np.asarray(rec.truth["ldv_sleeper_times_s"])
    truth_v = np.asarray(rec.truth["speed_kmh"]) / 3.6
    return found, compare_passages(found.centre_times_s, found.speeds_m_s, truth_t, truth_v)


@pytest.mark.parametrize("level", [True, False])
@pytest.mark.parametrize("case", ["constant", "varying"])
def test_sleepers_found_with_the_issue_accuracy(case, level, request):
    rec = request.getfixturevalue(case)
    assert not rec.has_camera
    found, acc = _accuracy(rec, level)
    assert acc.found_fraction >= 0.97
    # With the level every sleeper and nothing else; without, a spurious one may slip in
    # where the run accelerates hardest (6 -> 28 km/h within 48 sleepers).
    assert acc.n_extra <= (0 if level else 0.05 * acc.n_reference)
    assert acc.median_abs_time_error_s < 5e-3
    assert acc.median_abs_speed_error < 0.03
    assert found.used_signal_level is level
    # The pattern stands well above the refusal threshold (pure noise gives about 2).
    assert found.pattern_z > 5
    assert np.median(found.confidence) > 0.97


def test_no_sleeper_cut_by_the_record_ends(constant):
    found = find_passages(constant.ldv_velocity, SPACING, WIDTH,
                          signal_level=constant.signal_level)
    half_s = 0.5 * WIDTH / (25.0 / 3.6)  # the spot's time on half a sleeper
    assert found.centre_times_s[0] >= half_s
    assert found.centre_times_s[-1] <= constant.ldv_velocity.duration_s - half_s
    # ... and the first and last sleepers' speeds are as good as the others'.
    assert np.max(np.abs(found.speeds_m_s * 3.6 / 25.0 - 1)) < 0.02


def test_signal_level_sharpens_the_centres(constant):
    _, with_level = _accuracy(constant, True)
    _, without = _accuracy(constant, False)
    assert with_level.median_abs_time_error_s < without.median_abs_time_error_s


@pytest.fixture(scope="module")
def pure_noise():
    from railldv.speckle import simulate_speckle

    return simulate_speckle(load_config("ballasted"), 15.0, 4.0, fs_hz=100e3, seed=9,
                            task="no-sleepers").astype(np.float32)


@pytest.mark.parametrize("level", [False, True])
def test_pure_noise_is_refused_not_sleepers(level, pure_noise):
    noise = pure_noise
    rng = generator(9, "no-sleepers-level")
    lv = Channel(np.clip(0.5 + 0.1 * rng.standard_normal(noise.size), 0, 1).astype(np.float32),
                 100e3, "1") if level else None
    with pytest.raises(InputSignalError, match="no sleeper pattern"):
        find_passages(Channel(noise, 100e3, "m/s"), SPACING, WIDTH, signal_level=lv)


def test_beat_tracker_recovers_a_pulse_train_with_changing_period():
    # Pulses at a period growing from 40 to 60 frames, with small noise.
    gaps = np.linspace(40, 60, 30)
    pulses = np.rint(20 + np.concatenate([[0], np.cumsum(gaps)])).astype(int)
    strength = 0.05 * generator(1, "beats").standard_normal(pulses[-1] + 30)
    strength[pulses] += 1.0
    period = np.interp(np.arange(strength.size), pulses[1:], gaps)
    assert np.array_equal(track_beats(strength, period, 5.0), pulses)


def test_speeds_exact_for_a_quadratic_time_per_sleeper():
    i = np.arange(30.0)
    t = 1.0 + 0.05 * i + 4e-4 * i**2  # decelerating
    expected = SPACING / (0.05 + 8e-4 * i)
    assert np.allclose(smoothed_speeds_m_s(t, SPACING), expected, rtol=1e-9)


def test_compare_passages_counts_misses_extras_and_offsets():
    ref = np.arange(20) * 0.1
    v = np.full(20, 6.0)
    found = np.delete(ref + 0.004, 7)
    found = np.sort(np.append(found, 1.25))  # one miss, one extra between two sleepers
    a = compare_passages(found, np.full(found.size, 6.6), ref, v)
    assert a.n_found == 19 and a.found_fraction == pytest.approx(0.95)
    assert a.n_extra == 1
    assert a.median_abs_time_error_s == pytest.approx(0.004)
    assert a.median_abs_speed_error == pytest.approx(0.1)


def test_fading_is_fully_developed_speckle():
    intensity = fading(generator(3, "fading"), 400_000, 4.5e-5, 100e3)
    assert intensity.mean() == pytest.approx(1.0, rel=0.03)
    # Exponential: variance = mean^2, P(I < 0.1) = 1 - exp(-0.1).
    assert intensity.var() == pytest.approx(1.0, rel=0.08)
    assert np.mean(intensity < 0.1) == pytest.approx(1 - math.exp(-0.1), rel=0.05)


def test_dropouts_follow_the_mean_return():
    s = SurfaceScattering(sleeper_texture_sigma=0.0, ballast_texture_sigma=0.0)
    n = 300_000
    rng = generator(4, "dropouts")
    for mean in (s.sleeper_return, s.ballast_return):
        out = surface_signal(rng, np.full(n, mean), 4.5e-5, 100e3, 1550e-9, s)
        expected = 1 - math.exp(-s.dropout_intensity / mean)
        assert np.mean(out.dropped) == pytest.approx(expected, rel=0.1)
        assert np.all(out.spikes_m_s[~out.dropped] == 0)
        # The largest spike is a pi/2 phase step per sample.
        assert np.abs(out.spikes_m_s).max() <= 1550e-9 / (4 * math.pi) * math.pi / 2 * 100e3


def test_on_sleeper_marks_the_sleeper_width():
    x = np.array([0.0, 0.109, 0.111, 0.3, 0.6 - 0.109, 1.2 + 0.05])
    assert on_sleeper(x, SPACING, WIDTH).tolist() == [True, True, False, False, True, True]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(-5, 5), min_size=1, max_size=41), st.floats(0.1, 10.0))
def test_median_in_place_is_numpys_median_with_ties(values, scale):
    x = np.asarray(values, float) * scale  # few distinct values: many ties
    buf = x.copy()
    assert median_in_place(buf, np.empty(x.size), np.empty(x.size)) == np.median(x)


def test_median_in_place_of_noise_with_spikes():
    rng = generator(5, "median")
    for n in (99, 100):
        x = rng.standard_normal((300, n))
        x[rng.random(x.shape) < 0.15] = 1e3  # dropout spikes
        got = [median_in_place(row.copy(), np.empty(n), np.empty(n)) for row in x]
        assert np.array_equal(got, np.median(x, axis=1))


def test_frame_features_against_a_direct_computation():
    rng = generator(6, "frames")
    v = rng.standard_normal(1050).astype(np.float32)
    level = rng.uniform(0.0, 1.0, 1050).astype(np.float32)
    level[::7] = 0.0  # clipped to 1e-6 before the log
    out = frame_features(v, level, 100, 0.5)
    frames = v[:1000].astype(float).reshape(10, 100)
    jumps = np.abs(np.diff(np.concatenate([[0.5], v[:1000].astype(float)])))
    assert np.allclose(out[:, 0], np.log(np.sqrt(jumps).reshape(10, 100).mean(axis=1) + 1e-9))
    assert np.array_equal(out[:, 1], np.median(frames, axis=1))
    logs = np.log(np.maximum(level[:1000].astype(float), 1e-6)).reshape(10, 100)
    assert np.allclose(out[:, 2], logs.mean(axis=1), rtol=0, atol=1e-12)
    # No sample before the first: the first frame averages its 99 inner jumps only.
    first = frame_features(v, level, 100, math.nan)[0, 0]
    assert first == pytest.approx(math.log(np.sqrt(jumps[1:100]).mean() + 1e-9))


@pytest.mark.parametrize("period", [37.0, 52.5, 90.0])
def test_pitch_frequency_of_an_on_off_pattern_not_its_half_or_double(period):
    duty, window = 0.37, 600
    frames = np.arange(window)
    phase = (frames / period) % 1.0
    s = (phase < duty).astype(float) + 0.1 * generator(7, "pitch").standard_normal(window)
    n_fft = 2048
    spectrum = np.abs(np.fft.rfft((s - s.mean()) * np.hanning(window), n_fft))
    f0 = best_pitch_frequency(spectrum, 1.0 / n_fft, 1.0 / 200, 1.0 / 10, duty)
    # Within one FFT bin of the fundamental (the harmonic sums take the nearest bins).
    assert 1.0 / f0 == pytest.approx(period, rel=period / n_fft)


def test_local_maxima_take_the_first_frame_of_a_plateau():
    x = np.array([3.0, 1.0, 2.0, 2.0, 0.0, 5.0, 5.0, 5.0, 1.0, 4.0])
    assert local_maxima(x).tolist() == [0, 2, 5, 9]
