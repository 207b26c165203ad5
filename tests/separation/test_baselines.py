"""Baselines: same call shape and identities as separate(); each does its job."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.errors import InputSignalError, InvalidParameterError
from railldv.separation import Separation, baselines
from railldv.separation.filters import split_bands

FS = 100e3


def _smooth(n=2000):
    t = np.arange(n) / FS
    return 1e-3 * np.sin(2 * np.pi * 400 * t) + 5e-4 * np.sin(2 * np.pi * 900 * t)


@pytest.mark.parametrize("name", sorted(baselines.BASELINES))
def test_call_shape_and_identities(name):
    x = _smooth() + 1e-4 * np.random.default_rng(0).standard_normal(2000)
    res = baselines.BASELINES[name](x, FS)
    assert isinstance(res, Separation) and len(res) == 2000
    assert np.allclose(res.large_spikes + res.imputed, x, atol=1e-18)
    assert np.max(np.abs(res.residual)) < 1e-3 * np.std(x)
    with pytest.raises(InputSignalError, match="once per segment"):
        baselines.BASELINES[name]([x, x[:700]], FS)


def test_direct_is_step_3_on_the_raw_signal():
    x = np.random.default_rng(1).standard_normal(1000)
    res = baselines.direct(x, FS)
    x2, xi2 = split_bands(x, FS, 0.0, 2000.0, 4)
    assert np.array_equal(res.vibration, x2) and np.array_equal(res.small_spikes, xi2)
    assert not res.labelled.any() and np.array_equal(res.large_spikes, np.zeros(1000))


@pytest.mark.parametrize("name", ["median", "hampel"])
def test_isolated_spikes_are_removed(name):
    clean = _smooth()
    x = clean.copy()
    x[[300, 900, 1500]] += [0.05, -0.08, 0.03]
    res = baselines.BASELINES[name](x, FS)
    assert np.max(np.abs(res.imputed - clean)) < 5e-5
    if name == "hampel":
        assert set(np.flatnonzero(res.labelled)) == {300, 900, 1500}


def test_hampel_leaves_a_smooth_signal_alone():
    clean = _smooth()
    res = baselines.hampel_filter(clean, FS)
    assert not res.labelled.any() and np.array_equal(res.imputed, clean)


def test_wavelet_denoising_reduces_white_noise():
    clean = _smooth(4096)
    noisy = clean + 2e-4 * np.random.default_rng(2).standard_normal(4096)
    res = baselines.wavelet_denoise(noisy, FS, params={"f_high_hz": 20_000.0}, level=4)
    assert np.std(res.imputed - clean) < 0.6 * np.std(noisy - clean)


def test_nan_is_interpolated_and_bad_options_rejected():
    x = _smooth()
    x[[10, 11, 500]] = np.nan
    res = baselines.median_filter(x, FS)
    assert res.labelled[[10, 11, 500]].all() and np.isfinite(res.vibration).all()
    with pytest.raises(InvalidParameterError, match="odd"):
        baselines.median_filter(x, FS, kernel_size=4)
    with pytest.raises(InvalidParameterError, match="half_window"):
        baselines.hampel_filter(x, FS, half_window=0)
    with pytest.raises(InvalidParameterError, match="wavelet"):
        baselines.wavelet_denoise(x, FS, wavelet="nope")
    with pytest.raises(InputSignalError, match="at least 2"):
        baselines.direct(np.ones(1), FS)
