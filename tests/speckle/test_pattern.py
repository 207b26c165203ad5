"""First-order statistics of the speckle pattern (Eqs. B.7-B.8) and its determinism."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from railldv.config import load_config
from railldv.speckle import draw_pattern, speckle_geometry

# goodness-of-fit level: with a fixed seed, reject the model law only below this p-value
P_MIN = 1e-3


@pytest.fixture(scope="module")
def big_pattern():
    params = load_config("vtrack", overrides={"speckle.mean_intensity": 2.5}).speckle
    geometry = speckle_geometry(params, 2.0)
    return params, geometry, draw_pattern(params, geometry, -10_000, 9_999, seed=11, task=3)


def test_intensity_is_negative_exponential(big_pattern):
    params, _, pattern = big_pattern
    intensity = pattern.intensity.ravel()
    assert intensity.size == 60_000 and np.all(intensity > 0)
    fit = stats.kstest(intensity, "expon", args=(0.0, params.mean_intensity))
    assert fit.pvalue > P_MIN
    # Eq. B.7: mean = standard deviation = <I_S>
    assert intensity.mean() == pytest.approx(2.5, rel=0.03)
    assert intensity.std() == pytest.approx(2.5, rel=0.03)


def test_phase_is_uniform_on_minus_pi_pi(big_pattern):
    _, _, pattern = big_pattern
    phase = pattern.phase_rad.ravel()
    assert phase.min() >= -np.pi and phase.max() < np.pi
    assert stats.kstest(phase, "uniform", args=(-np.pi, 2 * np.pi)).pvalue > P_MIN
    # independent of the intensity of the same speckle
    rho = stats.spearmanr(phase, pattern.intensity.ravel()).statistic
    assert abs(rho) < 4 / np.sqrt(phase.size)


def test_columns_are_misaligned_across(big_pattern):
    _, geometry, pattern = big_pattern
    n = geometry.grid_across
    offsets = pattern.offsets
    assert offsets.min() >= 0 and offsets.max() < n
    counts = np.bincount(offsets, minlength=n)
    assert stats.chisquare(counts).pvalue > P_MIN  # uniform over 0 ... n - 1 grid cells
    # neighbouring columns share their speckle boundaries only by chance (1 / n)
    same = np.mean(offsets[1:] == offsets[:-1])
    assert stats.binomtest(int(same * (offsets.size - 1)), offsets.size - 1, 1 / n).pvalue > P_MIN
    assert same < 3 / n


def test_a_longer_pattern_extends_a_shorter_one_at_any_speed():
    params = load_config("vtrack").speckle
    slow, fast = speckle_geometry(params, 2.0), speckle_geometry(params, 20.0)
    short = draw_pattern(params, slow, -3, 12, seed=5, task="sleeper")
    long = draw_pattern(params, fast, -40, 90, seed=5, task="sleeper")
    rows = slice(-3 - long.first_column, 12 - long.first_column + 1)
    np.testing.assert_array_equal(long.intensity[rows], short.intensity)
    np.testing.assert_array_equal(long.phase_rad[rows], short.phase_rad)
    np.testing.assert_array_equal(long.offsets[rows], short.offsets)
    other = draw_pattern(params, slow, -3, 12, seed=5, task="other")
    assert not np.array_equal(other.intensity, short.intensity)


def test_column_sums_count_the_detector_rows():
    params = load_config("vtrack").speckle
    geometry = speckle_geometry(params, 5.0)
    pattern = draw_pattern(params, geometry, 0, 499, seed=2)
    rows = pattern.rows_covered(geometry.detector_across_cells)
    # every column covers exactly the detector's A n rows, whatever its misalignment
    assert np.all(rows.sum(axis=1) == geometry.detector_across_cells)
    sums = pattern.column_sums(geometry.detector_across_cells, 0.0)
    expected = (rows * np.sqrt(pattern.intensity) * np.exp(-1j * pattern.phase_rad)).sum(axis=1)
    np.testing.assert_allclose(sums, expected, rtol=1e-14)
