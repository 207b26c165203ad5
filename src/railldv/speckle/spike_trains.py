"""Measured-like speckle noise: heavy-tailed spike trains with dropout bursts.

Not a physical model but an empirical one, shaped like what a train-borne LDV
records (Section 2.1, Fig. 2 of the paper; Rothberg 2006): a third noise source
for evaluating separation methods on noise neither simulator wrote.

- **Spikes** arrive as a Poisson process whose rate scales with the number of
  speckles passing per second, ``spikes_per_speckle * v / d`` (a fade per few
  speckles); each is a Gaussian pulse of width ``d / v`` times a log-uniform factor
  in [0.1, 1] (at least 0.3 samples), random sign, and an amplitude from a Pareto
  law (tail index ``tail_index``: finite mean, infinite variance for index < 2).
- **Background**: Student-t (3 degrees of freedom) white noise, the pseudo-vibration
  floor.
- **Dropout bursts**: a Poisson number of bursts (``bursts_per_s``) of geometric
  length (mean ``burst_mean_samples``) during which the demodulator outputs
  garbage, white noise ``burst_gain`` times the spike scale, or (with probability
  ``nan_burst_share``) NaN, a marked dropout.

Amplitudes are relative (spike scale 1); callers scale the noise to a target SNR.
Draws come from ``generator(seed, "spike-train", task, ...)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railldv.errors import InvalidParameterError
from railldv.rng import generator
from railldv.units import check_positive, check_speed_kmh


@dataclass(frozen=True)
class SpikeTrainModel:
    """Settings of the spike-train noise (module docstring)."""

    spot_diameter_m: float = 0.19e-3
    spikes_per_speckle: float = 0.3
    tail_index: float = 1.5
    background: float = 0.05
    bursts_per_s: float = 40.0
    burst_mean_samples: float = 12.0
    burst_gain: float = 3.0
    nan_burst_share: float = 0.3

    def __post_init__(self) -> None:
        for name in ("spot_diameter_m", "spikes_per_speckle", "tail_index",
                     "burst_mean_samples"):
            check_positive(name, getattr(self, name))
        for name in ("background", "bursts_per_s", "burst_gain"):
            if not getattr(self, name) >= 0:
                raise InvalidParameterError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not 0 <= self.nan_burst_share <= 1:
            raise InvalidParameterError(
                f"nan_burst_share must be in [0, 1], got {self.nan_burst_share}")


def spike_train_noise(model: SpikeTrainModel, speed_kmh: float, n_samples: int, fs_hz: float,
                      *, seed: int = 0, task: str | int = 0) -> np.ndarray:
    """One realisation of the noise, relative amplitude; NaN in marked dropout bursts."""
    fs = check_positive("fs_hz", fs_hz)
    v = check_speed_kmh(speed_kmh) / 3.6
    if not (isinstance(n_samples, int | np.integer) and n_samples >= 1):
        raise InvalidParameterError(f"n_samples must be an integer >= 1, got {n_samples!r}")
    n = int(n_samples)
    rng = generator(seed, "spike-train", task, "spikes")
    duration = n / fs
    width_samples = model.spot_diameter_m / v * fs
    count = int(rng.poisson(model.spikes_per_speckle * v / model.spot_diameter_m * duration))
    centres = rng.uniform(0, n, count)
    widths = np.maximum(0.3, width_samples * 10.0 ** rng.uniform(-1.0, 0.0, count))
    amps = rng.choice([-1.0, 1.0], count) * (rng.pareto(model.tail_index, count) + 1.0)
    out = model.background * rng.standard_t(3, n)
    idx = np.arange(n)
    for c, w, a in zip(centres, widths, amps, strict=True):
        lo, hi = max(0, int(c - 6 * w) - 1), min(n, int(c + 6 * w) + 2)
        out[lo:hi] += a * np.exp(-0.5 * ((idx[lo:hi] - c) / w) ** 2)
    burst_rng = generator(seed, "spike-train", task, "bursts")
    for _ in range(int(burst_rng.poisson(model.bursts_per_s * duration))):
        start = int(burst_rng.integers(0, n))
        length = int(burst_rng.geometric(1.0 / model.burst_mean_samples))
        stop = min(n, start + length)
        if burst_rng.random() < model.nan_burst_share:
            out[start:stop] = np.nan
        else:
            out[start:stop] = model.burst_gain * burst_rng.standard_normal(stop - start)
    return out


def expected_spike_rate_hz(model: SpikeTrainModel, speed_kmh: float) -> float:
    """Mean spike arrival rate spikes_per_speckle * v / d [1/s]."""
    return model.spikes_per_speckle * check_speed_kmh(speed_kmh) / 3.6 / model.spot_diameter_m


