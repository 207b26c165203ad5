"""The default (robust) method: what its refinement adds to the paper's Steps 1-2.

Proved here on signals with a known answer: a spike wider than a Haar pair, which
Step 1 cannot see, is rejected; on Gaussian noise (the kurtosis gate closed) short
windows vote instead; the result scales with the input; a dropout takes the band-limited
fit. The held-out accuracy on three noise sources is in tests/studies.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import railldv
from railldv.config import SeparationParams
from railldv.errors import InvalidParameterError
from railldv.metrics import pearson_correlation
from railldv.rng import generator
from railldv.separation import METHODS, separate_paper
from railldv.separation.robust import excess_kurtosis, refine

sys.path.insert(0, str(Path(__file__).parent))
from _invariants import assert_separation_invariants

FS_HZ = 100e3
N = 4000


def _vibration():
    t = np.arange(N) / FS_HZ
    return 1e-3 * (np.sin(2 * np.pi * 180 * t) + 0.5 * np.sin(2 * np.pi * 610 * t + 1.0))


def _wide_spikes(seed):
    """Gaussian background plus 12 bumps (sigma 4 samples) of 3 x the vibration amplitude."""
    rng = generator(seed, "robust-test")
    noise = 0.1e-3 * rng.standard_normal(N)
    idx = np.arange(N)
    for centre in rng.uniform(100, N - 100, 12):
        noise += rng.choice([-5e-3, 5e-3]) * np.exp(-0.5 * ((idx - centre) / 4.0) ** 2)
    return noise


def test_default_is_robust_and_paper_keeps_the_paper():
    assert SeparationParams().method == "robust"
    x = _vibration() + _wide_spikes(0)
    assert np.array_equal(METHODS["paper"](x, FS_HZ).vibration,
                          railldv.separate(x, FS_HZ, {"method": "paper"}).vibration)
    assert np.array_equal(METHODS["default"](x, FS_HZ).vibration,
                          railldv.separate(x, FS_HZ).vibration)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_wide_spikes_the_haar_labels_miss_are_rejected(seed):
    vib = _vibration()
    x = vib + _wide_spikes(seed)
    paper = separate_paper(x, FS_HZ)
    robust = railldv.separate(x, FS_HZ)
    c_paper = pearson_correlation(paper.vibration, vib)
    c_robust = pearson_correlation(robust.vibration, vib)
    # bumps wider than a Haar pair: Step 1 labels only their flanks (measured 0.89-0.95;
    # the default 0.960-0.982, its median of three giving up a little to the paper's x1)
    assert c_paper < 0.955 and c_robust > 0.955 and c_robust > c_paper + 0.03
    assert_separation_invariants(x, robust, FS_HZ, robust.params)


def _hampel_reference(x, h=3, n_sigmas=3.0):
    from numpy.lib.stride_tricks import sliding_window_view

    windows = sliding_window_view(np.pad(x, h, mode="reflect"), 2 * h + 1)
    med = np.median(windows, axis=1)
    mad = 1.4826 * np.median(np.abs(windows - med[:, None]), axis=1)
    return np.where(np.abs(x - med) > n_sigmas * mad, med, x)


def test_gaussian_noise_takes_the_short_window_vote():
    """Excess kurtosis of a Gaussian residual is about 0, below the gate: no refinement;
    x1 is the per-sample median of the paper's x1, a 5-sample running median and a Hampel
    identifier (+-3 samples, 3 MADs) of x0, here against SciPy / NumPy references."""
    from scipy import ndimage

    vib = _vibration()
    x = vib + 0.3e-3 * generator(3, "robust-gauss").standard_normal(N)
    paper = separate_paper(x, FS_HZ)
    default = railldv.separate(x, FS_HZ)
    votes = np.stack([paper.imputed, ndimage.median_filter(x, size=5, mode="nearest"),
                      _hampel_reference(x)])
    np.testing.assert_allclose(default.imputed, np.median(votes, axis=0), rtol=1e-12,
                               atol=1e-15)
    assert not np.array_equal(default.imputed, paper.imputed)
    # with the gate open (kurtosis -2 is the minimum) the refinement runs instead
    opened = railldv.separate(x, FS_HZ, {"robust_min_kurtosis": -2.0})
    assert not np.allclose(opened.imputed, default.imputed)
    # with no passes, nothing runs: the paper's result bit for bit
    none = railldv.separate(x, FS_HZ, {"robust_iterations": 0})
    assert np.array_equal(none.vibration, paper.vibration)


def test_scale_invariant():
    x = _vibration() + _wide_spikes(4)
    ref = railldv.separate(x, FS_HZ)
    for factor in (1e-200, 3.0, 1e200):
        out = railldv.separate(x * factor, FS_HZ)
        np.testing.assert_allclose(out.vibration / factor, ref.vibration, rtol=1e-9,
                                   atol=1e-12 * np.max(np.abs(ref.vibration)))
        assert np.array_equal(out.labelled, ref.labelled)


def test_dropouts_take_the_band_limited_fit():
    vib = _vibration()
    x = vib + _wide_spikes(5)
    gap = slice(2000, 2030)
    x[gap] = np.nan
    sep = railldv.separate(x, FS_HZ)
    assert sep.labelled[gap].all() and np.isfinite(sep.vibration).all()
    assert np.all(np.isnan(sep.noise[gap]))
    # a 30-sample gap in a 180-610 Hz signal is bridged (measured 0.4 %; the paper 11 %)
    assert np.max(np.abs(sep.vibration[gap] - vib[gap])) < 0.03 * np.max(np.abs(vib))


def test_refine_fixed_points():
    rng = generator(6, "robust-refine")
    x = rng.standard_normal(1000)
    same, kept = refine(x, x.copy(), FS_HZ, 2000.0, 4, 3.0, 0, 6.0)
    assert kept is None and np.array_equal(same, x)
    const = np.full(1000, 0.5)
    same, kept = refine(const, const.copy(), FS_HZ, 2000.0, 4, 3.0, 4, -2.0)
    assert kept is None and np.array_equal(same, const)  # round-off residual only


def test_excess_kurtosis_closed_forms():
    rng = generator(7, "kurtosis")
    assert excess_kurtosis(rng.standard_normal(200_000)) == pytest.approx(0.0, abs=0.05)
    assert excess_kurtosis(rng.laplace(size=200_000)) == pytest.approx(3.0, abs=0.15)
    assert excess_kurtosis(rng.uniform(size=200_000)) == pytest.approx(-1.2, abs=0.02)


@pytest.mark.parametrize("bad", [{"method": "best"}, {"robust_threshold": 0.0},
                                 {"robust_iterations": -1}, {"robust_min_kurtosis": -3.0}])
def test_bad_robust_settings(bad):
    with pytest.raises(InvalidParameterError):
        railldv.separate(np.zeros(500), FS_HZ, bad)


@pytest.mark.parametrize("seed", [0, 1])
def test_default_is_a_per_sample_median_of_three(seed):
    """The default's x1 is the per-sample median of the refined fit, the paper's x1 and a
    running median of x0 over one of the candidate lengths (25-101 samples): a median of
    three lies between any two of them, here the paper's x1 and SciPy's running median."""
    from scipy import ndimage

    from railldv.separation.robust import candidate_windows

    x = _vibration() + _wide_spikes(seed)
    default = railldv.separate(x, FS_HZ)
    paper = separate_paper(x, FS_HZ)
    tol = 1e-12 * np.max(np.abs(x))

    def between(window):
        rm = ndimage.median_filter(x, size=window, mode="nearest")
        lo, hi = np.minimum(paper.imputed, rm), np.maximum(paper.imputed, rm)
        return np.all(default.imputed >= lo - tol) and np.all(default.imputed <= hi + tol)

    assert sum(between(w) for w in candidate_windows(FS_HZ, 2000.0)) == 1
    assert not np.array_equal(default.imputed, paper.imputed)  # the refinement ran
    # the labels are the samples it changed
    assert np.array_equal(default.labelled, default.imputed != x)


def test_adapted_window_is_the_longest_the_fit_allows():
    """A ramp is its own running median at any length (the median of a monotone window
    is its centre sample, the nearest-value ends included): the longest candidate. A sine
    near f_H is flattened by any window past half its period: the shortest. In between,
    the window shortens as the fit's frequency rises."""
    from railldv.separation.robust import WINDOW_LOSS, _adapted_window, candidate_windows

    windows = candidate_windows(FS_HZ, 2000.0)
    assert list(windows) == [25, 37, 51, 77, 101]
    t = np.arange(N) / FS_HZ
    assert _adapted_window(np.linspace(-1.0, 3.0, N), windows, WINDOW_LOSS) == 101
    chosen = [_adapted_window(np.sin(2 * np.pi * f * t), windows, WINDOW_LOSS)
              for f in (100.0, 300.0, 600.0, 1900.0)]
    assert chosen[-1] == 25 and chosen[0] > 25
    assert chosen == sorted(chosen, reverse=True)
