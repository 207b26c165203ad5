"""The default's median of five at high speed (issue 16): where the adapted window stays at
half a period of f_H and the smoother replaced few samples, a short running median and a
Hampel identifier of x0 vote too."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

import railldv
from railldv.config import SeparationParams
from railldv.rng import generator
from railldv.separation import arima, robust
from railldv.separation.filters import butterworth, pad_length, sosfiltfilt_odd
from railldv.separation.smoother import CUTOFF_RATIO, despiked, spline_lambda
from railldv.separation.spikes import label_spikes

FS_HZ = 100e3
F_HIGH_HZ = 2000.0
N = 2000


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, (5, 7), elements=st.floats(-1e6, 1e6)),
       arrays(np.bool_, 7))
def test_median_of_five_is_the_middle_value(values, finite):
    out = robust._median_of_five(*values, finite)
    assert np.array_equal(out[finite], np.median(values, axis=0)[finite])
    assert np.array_equal(out[~finite], values[0][~finite])  # a dropout: the fit


def test_replaced_share_and_short_window_closed_forms():
    kept = np.array([True, False, False, True, False])
    finite = np.array([True, True, True, True, False])
    assert robust._replaced_share(kept, finite) == pytest.approx(0.5)  # 2 of 4 measured
    assert robust._replaced_share(np.zeros(3, np.bool_), np.zeros(3, np.bool_)) == 0.0
    assert robust.five_vote_window(25) == 15  # 0.6 of the 12-sample half-width: 7
    assert robust.five_vote_window(51) == 31
    assert robust.five_vote_window(3) == 1


def _segment(n_spikes, seed=0):
    """Vibration near f_H (the adapted window stays at 25) plus n_spikes one-sample spikes
    of Pareto-tailed amplitude (heavy tails: the gate stays open however dense they are)."""
    rng = generator(seed, "five-vote-test")
    t = np.arange(N) / FS_HZ
    x = np.sin(2 * np.pi * 1300 * t) + 0.6 * np.sin(2 * np.pi * 1800 * t + 0.4)
    x += 0.05 * rng.standard_normal(N)
    at = rng.choice(np.arange(20, N - 20), n_spikes, replace=False)
    x[at] += rng.choice([-2.0, 2.0], n_spikes) * (1.0 + rng.pareto(1.0, n_spikes))
    return x / np.max(np.abs(x))


def _candidates(xs):
    """The default's intermediate estimates, rebuilt from the public pieces: (paper's x1,
    despiked x1, kept, adapted window), with SciPy's running medians for the start."""
    p = SeparationParams()
    x1, _, _ = arima.impute_numba(xs, label_spikes(xs, p.spike_percent), p.ar_order,
                                  p.diff_order, p.ma_order)
    sos, zi = butterworth(p.filter_order, F_HIGH_HZ, FS_HZ, "lowpass")
    pad = pad_length(N, F_HIGH_HZ, FS_HZ)
    assert robust.excess_kurtosis(xs - sosfiltfilt_odd(sos, zi, x1, pad)) > 6  # gate open
    start = sosfiltfilt_odd(sos, zi, ndimage.median_filter(x1, 25, mode="nearest"), pad)
    current, kept, ran = despiked(xs, start, spline_lambda(CUTOFF_RATIO * F_HIGH_HZ, FS_HZ),
                                  p.robust_iterations, p.robust_threshold)
    assert ran
    windows = robust.candidate_windows(FS_HZ, F_HIGH_HZ)
    window = robust._adapted_window(sosfiltfilt_odd(sos, zi, current, pad), windows,
                                    robust.WINDOW_LOSS)
    return x1, current, kept, window


def _refined(xs, x1):
    p = SeparationParams()
    out, kept = robust.refine(xs, x1, FS_HZ, F_HIGH_HZ, p.filter_order, p.robust_threshold,
                              p.robust_iterations, p.robust_min_kurtosis)
    assert kept is not None
    return out


def test_sparse_spikes_at_high_speed_take_the_median_of_five():
    xs = _segment(n_spikes=40)
    x1, current, kept, window = _candidates(xs)
    assert window == 25 and 1.0 - kept.mean() <= robust.FIVE_VOTE_SHARE
    five = np.median([current, x1, ndimage.median_filter(xs, 25, mode="nearest"),
                      ndimage.median_filter(xs, 15, mode="nearest"),
                      robust.hampel(xs, 3, 3.0)], axis=0)
    three = np.median([current, x1, ndimage.median_filter(xs, 25, mode="nearest")], axis=0)
    out = _refined(xs, x1)
    assert np.allclose(out, five, rtol=0, atol=1e-12)
    assert not np.allclose(out, three, rtol=0, atol=1e-6)
    # the fused path (no dropouts) runs the same kernel: bit for bit (a stale numba cache
    # of the fused kernel, keyed on _fused.py alone, ran the median of three here)
    assert np.array_equal(railldv.separate(xs, FS_HZ).imputed, out)


def test_dense_spikes_keep_the_median_of_three():
    """Above the share a short window follows the spikes: the median of three stays."""
    xs = _segment(n_spikes=300)
    x1, current, kept, window = _candidates(xs)
    assert 1.0 - kept.mean() > robust.FIVE_VOTE_SHARE
    three = np.median([current, x1, ndimage.median_filter(xs, window, mode="nearest")],
                      axis=0)
    assert np.allclose(_refined(xs, x1), three, rtol=0, atol=1e-12)
