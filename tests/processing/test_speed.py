"""Speed per sleeper from successive sleeper-centre times (Fig. 9c-d, top)."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.errors import InputSignalError, InvalidParameterError
from railldv.processing import interval_outliers, sleeper_speeds_kmh, sleeper_speeds_m_s
from railldv.rng import generator

SPACING_M = 0.6


def speed_kmh(t):
    """Field-like profile: 8 -> 28 km/h with a braking/accelerating swing (Fig. 9c)."""
    return 8.0 + 0.3 * t + 5.0 * np.sin(2 * np.pi * t / 25.0)


@pytest.fixture(scope="module")
def profile(passages_module):
    times = passages_module(lambda t: speed_kmh(t) / 3.6, SPACING_M, 60.0, t_start_s=0.0)
    return times, speed_kmh(times)


@pytest.fixture(scope="module")
def passages_module():
    from _recordings import passage_times

    return passage_times


def test_varying_profile_within_2_percent(profile):
    times, truth = profile
    est = sleeper_speeds_kmh(times, SPACING_M)
    rel = np.abs(est / truth - 1)
    assert len(times) > 200
    assert rel.max() < 0.02
    assert rel.max() < 1e-3  # exact times: only the finite-difference error remains


def test_with_camera_timing_jitter_within_2_percent(profile):
    """Sleeper centres picked from video: 0.5 ms RMS timing error (e.g. interpolated frames)."""
    times, truth = profile
    noisy = times + 0.5e-3 * generator(0, "camera-jitter").standard_normal(len(times))
    rel = np.abs(sleeper_speeds_kmh(noisy, SPACING_M) / truth - 1)
    # Inside: central difference, noise gain ~0.7 sigma/dt (<= 0.5 % here).
    assert rel[1:-1].max() < 0.02
    assert np.sqrt(np.mean(rel[1:-1] ** 2)) < 0.005
    # The two end sleepers use a one-sided stencil with ~3.5x the noise gain.
    assert rel[[0, -1]].max() < 0.05


def test_constant_acceleration_is_exact():
    # x = v0 t + a t^2 / 2 passes x = i d_s at t_i; the second-order difference is exact.
    v0, a = 3.0, 0.4
    x = np.arange(40) * SPACING_M
    t = (-v0 + np.sqrt(v0**2 + 2 * a * x)) / a
    np.testing.assert_allclose(sleeper_speeds_m_s(t, SPACING_M), v0 + a * t, rtol=1e-10)
    assert sleeper_speeds_kmh(t, SPACING_M)[0] == pytest.approx(3.0 * 3.6)


def test_two_sleepers_and_bad_input():
    np.testing.assert_allclose(sleeper_speeds_m_s([1.0, 1.2], 0.6), [3.0, 3.0])
    with pytest.raises(InputSignalError, match="at least 2"):
        sleeper_speeds_m_s([1.0], 0.6)
    with pytest.raises(InputSignalError, match="increase strictly"):
        sleeper_speeds_m_s([1.0, 1.0, 2.0], 0.6)
    with pytest.raises(InvalidParameterError, match="sleeper_spacing_m"):
        sleeper_speeds_m_s([1.0, 2.0], 0.0)


def test_missed_sleeper_is_flagged(profile):
    times, _ = profile
    gap = np.delete(times, 100)  # the camera missed sleeper 100
    flags = interval_outliers(gap)
    assert np.flatnonzero(flags).tolist() == [99, 100]
    assert not interval_outliers(times).any()
