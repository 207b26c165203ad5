"""Step 1: Haar spike indicators against PyWavelets; labels, ties, odd lengths, NaN."""

from __future__ import annotations

import numpy as np
import pytest
import pywt
from hypothesis import given, settings
from hypothesis import strategies as st

from railldv.errors import InputSignalError, InvalidParameterError
from railldv.separation.spikes import label_spikes, spike_count, spike_indicator


def _pywt_indicator(x):
    _, detail = pywt.dwt(x, "haar")
    return np.abs(pywt.idwt(None, detail, "haar"))[: len(x)]


def _reference_labels(x, percent):
    """The definition: a stable sort by R_d descending (ties by index), first k samples."""
    k = int(np.floor(percent * len(x) / 100 + 0.5))
    order = np.argsort(-_pywt_indicator(x), kind="stable")
    mask = np.zeros(len(x), dtype=bool)
    mask[order[:k]] = True
    return mask


@pytest.mark.parametrize("n", [2, 3, 10, 11, 720, 7201])
def test_indicator_equals_pywavelets_even_and_odd(n):
    x = np.random.default_rng(n).standard_normal(n)
    assert np.allclose(spike_indicator(x), _pywt_indicator(x), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("n", [8, 9])
def test_approximation_plus_detail_reconstruct_the_signal(n):
    x = np.random.default_rng(1).standard_normal(n)
    approx, detail = pywt.dwt(x, "haar")
    part_a = pywt.idwt(approx, None, "haar")[:n]
    part_d = pywt.idwt(None, detail, "haar")[:n]
    assert np.allclose(part_a + part_d, x, atol=1e-14)
    # Our closed form is the detail part: |x[2k] - x[2k+1]| / 2 on both samples of a pair.
    assert np.allclose(spike_indicator(x), np.abs(part_d), atol=1e-15)


def test_odd_length_last_sample_has_zero_indicator():
    x = np.array([0.0, 1.0, 5.0, -5.0, 100.0])
    assert spike_indicator(x)[-1] == 0.0
    assert np.array_equal(spike_indicator(x), [0.5, 0.5, 5.0, 5.0, 0.0])
    # 40 % of 5 = 2 samples: the pair (2, 3), never the lone last sample.
    assert np.array_equal(np.flatnonzero(label_spikes(x, 40)), [2, 3])


def test_labels_come_in_pairs_and_ties_go_to_the_earlier_index():
    x = np.array([0.0, 2.0, 0.0, 2.0, 0.0, 2.0, 0.0, 0.5])  # three tied pairs, one small
    assert np.array_equal(np.flatnonzero(label_spikes(x, 50)), [0, 1, 2, 3])
    # An odd count splits the last pair: its earlier sample is taken.
    assert np.array_equal(np.flatnonzero(label_spikes(x, 37.5)), [0, 1, 2])


def test_constant_signal_labels_the_first_samples():
    assert np.array_equal(np.flatnonzero(label_spikes(np.ones(8), 25)), [0, 1])


@pytest.mark.parametrize(("n", "percent", "expected"),
                         [(720, 25, 180), (7200, 25, 1800), (10, 25, 3), (10, 5, 1), (3, 10, 0),
                          (101, 25, 25), (7, 50, 4)])
def test_count_rounds_half_up(n, percent, expected):
    assert spike_count(n, percent) == expected


def test_random_ties_match_the_stable_sort_definition():
    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(1, 50))
        x = rng.integers(-2, 3, n).astype(float)  # many ties
        percent = float(rng.uniform(0, 99.9))
        assert np.array_equal(label_spikes(x, percent), _reference_labels(x, percent))


def test_nan_samples_are_always_labelled():
    x = np.random.default_rng(2).standard_normal(40)
    x[[3, 17, 18]] = np.nan
    labels = label_spikes(x, 25)
    assert labels[[3, 17, 18]].all()
    assert labels.sum() == 10
    # The partner of a NaN (sample 2 of pair (2, 3)) has no detail coefficient.
    assert np.isnan(spike_indicator(x)[2])
    # More NaN than the count: exactly the NaN samples.
    x[:20] = np.nan
    assert np.array_equal(label_spikes(x, 25), np.isnan(x))


def test_bad_arguments():
    with pytest.raises(InvalidParameterError):
        spike_count(10, 100)
    with pytest.raises(InvalidParameterError):
        spike_count(10, -1)
    with pytest.raises(InputSignalError):
        label_spikes(np.zeros((2, 4)), 25)


@settings(max_examples=50, deadline=None)
@given(
    x=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=300),
    percent=st.floats(0, 99.0),
)
def test_count_property(x, percent):
    labels = label_spikes(np.array(x), percent)
    assert labels.sum() == int(np.floor(percent * len(x) / 100 + 0.5))
    assert np.array_equal(labels, _reference_labels(np.array(x), percent))
