"""The measured-like spike-train noise: spike rate from the speckle passage rate, bursts."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.errors import InvalidParameterError
from railldv.speckle.spike_trains import (
    SpikeTrainModel,
    expected_spike_rate_hz,
    spike_train_noise,
)


def test_spike_rate_scales_with_speed_over_spot():
    model = SpikeTrainModel(background=0.0, bursts_per_s=0.0)
    assert expected_spike_rate_hz(model, 20.0) == pytest.approx(
        0.3 * (20 / 3.6) / 0.19e-3)
    counts = {}
    for speed in (2.0, 8.0):
        x = spike_train_noise(model, speed, 200_000, 100e3, seed=1)
        # isolated Gaussian pulses: count the local maxima of |x| above the smallest amplitude
        a = np.abs(x)
        peaks = (a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:]) & (a[1:-1] > 0.5)
        counts[speed] = peaks.sum() / 2.0  # per second of signal
    ratio = counts[8.0] / counts[2.0]
    assert ratio == pytest.approx(4.0, rel=0.25)  # overlaps at 8 km/h lower it a little


def test_bursts_and_nan_share():
    model = SpikeTrainModel(bursts_per_s=400.0, nan_burst_share=1.0)
    x = spike_train_noise(model, 8.0, 100_000, 100e3, seed=2)
    # 400 bursts of mean 12 samples over 100 000 samples: about 4.7 % NaN (overlaps)
    assert 0.03 < np.isnan(x).mean() < 0.065
    none = spike_train_noise(SpikeTrainModel(nan_burst_share=0.0), 8.0, 100_000, 100e3,
                             seed=2)
    assert np.isfinite(none).all()


def test_heavy_tail():
    model = SpikeTrainModel(bursts_per_s=0.0)
    x = spike_train_noise(model, 20.0, 100_000, 100e3, seed=3)
    kurt = np.mean((x - x.mean()) ** 4) / np.var(x) ** 2 - 3
    assert kurt > 10


@pytest.mark.parametrize("kwargs", [{"tail_index": 0.0}, {"nan_burst_share": 1.5},
                                    {"background": -1.0}])
def test_bad_settings_are_refused(kwargs):
    with pytest.raises(InvalidParameterError):
        SpikeTrainModel(**kwargs)
