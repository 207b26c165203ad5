"""Seeds, sample counts, chunking, the sleeper signal and bad input."""

from __future__ import annotations

import numpy as np
import pytest

import railldv
from railldv.config import load_config
from railldv.errors import InputSignalError, InvalidParameterError
from railldv.speckle import (
    add_speckle_noise,
    draw_pattern,
    simulate_speckle,
    simulate_speckle_diagnostics,
    speckle_geometry,
)
from railldv.speckle import simulate as simulate_module
from railldv.speckle.kernels import detector_field

CFG = load_config("vtrack")


def test_same_seed_same_noise_and_independent_streams():
    a = simulate_speckle(CFG, 10.0, 0.5, seed=0, task=0)
    np.testing.assert_array_equal(a, railldv.simulate_speckle(CFG, 10.0, 0.5, seed=0, task=0))
    for seed, task in ((1, 0), (0, 1), (0, "sleeper-3"), (5, 7)):
        b = simulate_speckle(CFG, 10.0, 0.5, seed=seed, task=task)
        lags = [np.corrcoef(a[lag:], b[: b.size - lag])[0, 1] for lag in range(0, 40, 3)]
        lags += [np.corrcoef(a[: a.size - lag], b[lag:])[0, 1] for lag in range(3, 40, 3)]
        assert np.max(np.abs(lags)) < 0.05, (seed, task)  # measured |r| <= 0.017 at lag 0


@pytest.mark.parametrize(("duration_s", "fs_hz"), [(0.0123, 44.1e3), (0.072, None),
                                                   (1e-4, 250e3), (0.002, 1.2e6)])
def test_exactly_round_duration_times_fs_samples(duration_s, fs_hz):
    x = simulate_speckle(CFG, 2.0, duration_s, fs_hz=fs_hz, seed=1)
    fs = CFG.ldv.sampling_rate_hz if fs_hz is None else fs_hz
    assert x.shape == (round(duration_s * fs),)
    assert x.dtype == np.float64 and np.all(np.isfinite(x))


def test_chunked_run_equals_one_pass_and_diagnostics(monkeypatch):
    whole = simulate_speckle(CFG, 12.0, 0.02, seed=4, task=2)
    d = simulate_speckle_diagnostics(CFG, 12.0, 0.02, seed=4, task=2)
    monkeypatch.setattr(simulate_module, "CHUNK_STEPS", 10_000)
    seen = []
    chunked = simulate_speckle(CFG, 12.0, 0.02, seed=4, task=2,
                               progress=lambda done, total: seen.append((done, total)))
    assert len(seen) > 3 and seen[-1] == (whole.size, whole.size)
    scale = np.max(np.abs(whole))
    np.testing.assert_allclose(chunked, whole, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(d.noise_m_s, whole, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(d.output_time_s, np.arange(whole.size) / 100e3)


def test_a_longer_run_starts_with_the_shorter_one():
    short = simulate_speckle(CFG, 8.0, 0.01, seed=3)
    long = simulate_speckle(CFG, 8.0, 0.03, seed=3)
    np.testing.assert_allclose(long[: short.size], short, rtol=0, atol=1e-12 * np.abs(short).max())


def test_sleeper_signal_keeps_vibration_and_noise():
    fs = CFG.ldv.sampling_rate_hz
    t = np.arange(7200) / fs
    vibration = 1e-3 * np.sin(2 * np.pi * 300 * t)
    sig = add_speckle_noise(vibration, CFG, 2.0, seed=9, task=12)
    assert sig.fs_hz == fs and sig.speed_kmh == 2.0
    np.testing.assert_array_equal(sig.vibration, vibration)
    np.testing.assert_array_equal(sig.noise, simulate_speckle(CFG, 2.0, 0.072, seed=9, task=12))
    np.testing.assert_array_equal(sig.signal, vibration + sig.noise)
    np.testing.assert_allclose(sig.time_s, t)
    other = add_speckle_noise(vibration, CFG, 2.0, seed=9, task=13)  # another sleeper
    assert not np.array_equal(other.noise, sig.noise)
    for bad in (np.zeros((3, 4)), np.array([]), np.array([0.0, np.nan])):
        with pytest.raises(InputSignalError):
            add_speckle_noise(bad, CFG, 2.0)


@pytest.mark.parametrize("speed", [0.0, -3.0, float("nan"), float("inf")])
def test_bad_speed(speed):
    with pytest.raises(InvalidParameterError, match="speed_kmh"):
        simulate_speckle(CFG, speed, 0.01)


@pytest.mark.parametrize("duration", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_duration(duration):
    with pytest.raises(InvalidParameterError, match="duration_s"):
        simulate_speckle(CFG, 2.0, duration)


def test_bad_rate_grid_and_too_short():
    for fs in (0.0, -100e3, float("nan")):
        with pytest.raises(InvalidParameterError, match="fs_hz"):
            simulate_speckle(CFG, 2.0, 0.01, fs_hz=fs)
    with pytest.raises(InvalidParameterError, match="shorter than one sample"):
        simulate_speckle(CFG, 2.0, 1e-6)
    # pydantic refuses grids below 1 in a config; a constructed one is refused here
    for key in ("grid_along", "grid_across"):
        speckle = CFG.speckle.model_construct(**{**CFG.speckle.model_dump(), key: 0})
        with pytest.raises(InvalidParameterError, match="must be >= 1"):
            speckle_geometry(speckle, 2.0)
    tiny = CFG.speckle.model_construct(**{**CFG.speckle.model_dump(), "detector_speckles": 1e-3})
    with pytest.raises(InvalidParameterError, match="smaller than one grid cell"):
        speckle_geometry(tiny, 2.0)


def test_kernel_refuses_a_pattern_that_does_not_cover_the_path():
    g = speckle_geometry(CFG.speckle, 2.0)
    pattern = draw_pattern(CFG.speckle, g, 0, 5, seed=0)
    sums = pattern.column_sums(g.detector_across_cells, 0.0)
    with pytest.raises(ValueError, match="does not cover"):
        detector_field(sums, 0, g.grid_along, g.detector_along_cells, 0, 2000)
