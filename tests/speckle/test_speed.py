"""Speed dependence on one surface: the RMS law, heavy tails and spike statistics (Fig. 5c-d)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import find_peaks, peak_widths
from scipy.stats import kurtosis

from railldv.config import load_config
from railldv.speckle import simulate_speckle, simulate_speckle_diagnostics, speckle_geometry

SPEEDS_KMH = (1, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20)
SURFACE_SPECKLES = 2000  # every speed scans the same 2000 speckles of the same pattern
SPIKE_THRESHOLD_M_S = 3e-3


@pytest.fixture(scope="module")
def same_surface():
    cfg = load_config("vtrack")
    out = {}
    for v in SPEEDS_KMH:
        tau = speckle_geometry(cfg.speckle, v).correlation_time_s
        out[v] = simulate_speckle(cfg, v, SURFACE_SPECKLES * tau, seed=0)
    return cfg.ldv.sampling_rate_hz, out


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def test_unfiltered_xi_scales_exactly_with_speed():
    """Same pattern, same detector steps: xi before the front end is proportional to v."""
    cfg = load_config("vtrack")
    runs = {}
    for v in (1.0, 2.0, 5.0, 20.0):
        duration = 20_000 * speckle_geometry(cfg.speckle, v).step_s  # 100 speckles
        runs[v] = simulate_speckle_diagnostics(cfg, v, duration, seed=2)
    common = runs[20.0].step
    for d in runs.values():
        common = np.intersect1d(common, d.step)
    assert common.size >= 20_000
    per_kmh = {v: d.xi_raw_m_s[np.isin(d.step, common)] / v for v, d in runs.items()}
    for v in runs:
        np.testing.assert_allclose(per_kmh[v], per_kmh[1.0], rtol=1e-12, atol=0)
        assert rms(per_kmh[v] * v) / v == pytest.approx(rms(per_kmh[1.0]), rel=1e-12)


def test_filtered_rms_rises_monotonically_and_almost_linearly(same_surface):
    _, runs = same_surface
    speeds = np.array(SPEEDS_KMH, dtype=float)
    values = np.array([rms(runs[v]) for v in SPEEDS_KMH])
    assert np.all(np.diff(values) > 0)
    slope, intercept = np.polyfit(speeds, values, 1)
    fitted = slope * speeds + intercept
    r2 = 1 - np.sum((values - fitted) ** 2) / np.sum((values - values.mean()) ** 2)
    assert r2 > 0.99  # measured 0.996
    ratio = values[SPEEDS_KMH.index(20)] / values[SPEEDS_KMH.index(2)]
    # the front end removes more of the (wider) spectrum at higher speed: below 10
    assert 6.0 < ratio < 10.0  # measured 7.7


def test_noise_is_heavy_tailed_at_low_speed(same_surface):
    _, runs = same_surface
    k2 = kurtosis(runs[2], fisher=False)
    k20 = kurtosis(runs[20], fisher=False)
    assert k2 > 50  # measured ~200; Gaussian noise has 3
    assert 3 < k20 < k2  # measured ~10


def spike_stats(x, fs_hz):
    """Spikes: peaks of |xi| above 3 mm/s with a prominence of at least half of that.

    Returns the rate [1/s], mean peak amplitude [m/s] and mean duration [s]
    (full width at half the peak, interpolated between samples).
    """
    a = np.abs(x)
    peaks, props = find_peaks(a, height=SPIKE_THRESHOLD_M_S, prominence=SPIKE_THRESHOLD_M_S / 2)
    widths = peak_widths(a, peaks, rel_height=0.5)[0] / fs_hz
    return peaks.size / (x.size / fs_hz), props["peak_heights"].mean(), widths.mean()


def test_spikes_get_more_frequent_larger_and_shorter_with_speed(same_surface):
    fs, runs = same_surface
    stats = {v: spike_stats(runs[v], fs) for v in (2, 6, 12, 20)}
    rate, amplitude, duration = (np.array([stats[v][i] for v in (2, 6, 12, 20)]) for i in range(3))
    assert np.all(np.diff(rate) > 0) and rate[-1] > 10 * rate[0]  # measured 230 -> 14100 /s
    assert np.all(np.diff(amplitude) > 0) and amplitude[-1] > 1.15 * amplitude[0]  # 8.0 -> 10.6
    assert np.all(np.diff(duration) < 0) and duration[-1] < 0.75 * duration[0]  # 44 -> 20 us
