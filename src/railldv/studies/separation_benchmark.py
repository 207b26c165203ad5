"""Separation methods on three independent noise sources, tuning and held-out seeds apart.

A case is one sleeper's Eq. 6 velocity fragment (the track simulator, the truth)
plus noise from one of three sources, scaled to a target SNR (Eq. 13 on the
finite samples):

- ``"appendix-b"``: the paper's speckle simulator (:func:`railldv.simulate_speckle`);
- ``"scatterers"``: random scatterers under a moving Gaussian beam
  (:mod:`railldv.speckle.scatterers`), NaN at amplitude dropouts;
- ``"spike-trains"``: measured-like heavy-tailed spike trains with dropout bursts
  (:mod:`railldv.speckle.spike_trains`).

Seeds by role. Every random stream of a case is keyed by a seed drawn from
``seed_sequence(base, "separation-benchmark", role, index)`` with role ``"tuning"``
or ``"held-out"``, so the two sets never share a track or a noise realisation;
methods are developed on ``"tuning"`` and reported on ``"held-out"`` only.

The oracle baseline of a case group (source, speed, SNR) is the best, by mean
vibration correlation over the group's seeds and sleepers, of the simple methods
over their parameter grids (:data:`BASELINE_GRID`), picked with the truth in hand.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import partial

import numpy as np

from railldv.config import RailLdvConfig
from railldv.metrics import pearson_correlation
from railldv.rng import seed_sequence

SOURCES = ("appendix-b", "scatterers", "spike-trains")
SPEEDS_KMH = (2.0, 4.0, 8.0, 12.0, 20.0)
SNRS_DB = (-5.0, 5.0)
ROLES = ("tuning", "held-out")


@dataclass(frozen=True)
class Case:
    """One benchmark signal with its truth (``signal = vibration + noise``; NaN = dropout)."""

    source: str
    speed_kmh: float
    snr_db: float
    role: str
    seed_index: int
    sleeper: int
    fs_hz: float
    vibration: np.ndarray
    noise: np.ndarray

    @property
    def signal(self) -> np.ndarray:
        return self.vibration + self.noise


@dataclass(frozen=True)
class Score:
    """Accuracy of one method on one case (correlations on the finite noise samples)."""

    source: str
    speed_kmh: float
    snr_db: float
    role: str
    seed_index: int
    sleeper: int
    method: str
    vibration_corr: float
    noise_corr: float


def case_seed(role: str, index: int, base: int = 0) -> int:
    """The seed of case set ``role`` (``"tuning"``/``"held-out"``), member ``index``."""
    if role not in ROLES:
        raise ValueError(f"role must be one of {ROLES}, got {role!r}")
    state = seed_sequence(base, "separation-benchmark", role, index).generate_state(1)
    return int(state[0])


def _oversampling(speed_kmh: float, fs_hz: float, spot_m: float) -> int:
    """Internal steps per sample: at least 30 per field decorrelation time w / v."""
    tau_samples = 0.5 * spot_m / (speed_kmh / 3.6) * fs_hz
    return int(min(64, max(2, math.ceil(30.0 / tau_samples))))


def raw_noise(source: str, config: RailLdvConfig, speed_kmh: float, n: int, fs_hz: float,
              seed: int, task: int) -> np.ndarray:
    """Unscaled noise of ``source`` for one case (NaN marks a dropout)."""
    if source == "appendix-b":
        from railldv.speckle import simulate_speckle

        return simulate_speckle(config, speed_kmh, n / fs_hz, fs_hz=fs_hz, seed=seed, task=task)
    if source == "scatterers":
        from railldv.speckle.scatterers import ScattererBeam, scatterer_ldv_noise

        spot = config.speckle.spot_diameter_m
        beam = ScattererBeam(spot_diameter_m=spot, wavelength_m=config.speckle.wavelength_m,
                             oversampling=_oversampling(speed_kmh, fs_hz, spot),
                             dropout_fraction=0.01)
        return scatterer_ldv_noise(beam, speed_kmh, n, fs_hz, seed=seed, task=task)
    if source == "spike-trains":
        from railldv.speckle.spike_trains import SpikeTrainModel, spike_train_noise

        model = SpikeTrainModel(spot_diameter_m=config.speckle.spot_diameter_m)
        return spike_train_noise(model, speed_kmh, n, fs_hz, seed=seed, task=task)
    raise ValueError(f"unknown noise source {source!r}; one of {SOURCES}")


def scaled_to_snr(vibration: np.ndarray, noise: np.ndarray, snr_db: float) -> np.ndarray:
    """``noise`` times the factor giving 20 log10(rms(vibration) / rms(noise)) = snr_db."""
    finite = np.isfinite(noise)
    rms_noise = float(np.sqrt(np.mean(noise[finite] ** 2)))
    rms_vib = float(np.sqrt(np.mean(vibration**2)))
    return noise * (rms_vib / rms_noise * 10.0 ** (-snr_db / 20.0))


def make_cases(config: RailLdvConfig, *, role: str, n_seeds: int, sleepers: Iterable[int],
               sources: Iterable[str] = SOURCES, speeds_kmh: Iterable[float] = SPEEDS_KMH,
               snrs_db: Iterable[float] = SNRS_DB, base_seed: int = 0, first_seed: int = 0,
               progress: Callable[[str], None] | None = None) -> list[Case]:
    """Every (source, speed, SNR, seed, sleeper) case of ``role``, seed indices
    ``first_seed`` to ``n_seeds - 1`` (a case is the same whichever others are built)."""
    from railldv import simulate_track

    sleepers = tuple(sleepers)
    fs_hz = 1.0 / config.simulation.time_step_s
    cases = []
    for speed in speeds_kmh:
        for index in range(first_seed, n_seeds):
            seed = case_seed(role, index, base_seed)
            run = simulate_track(config, speed, seed=seed, sleepers=sleepers)
            for sleeper in sleepers:
                vib = np.asarray(run.fragment(sleeper).velocity, float)
                for source in sources:
                    noise = raw_noise(source, config, speed, vib.size, fs_hz, seed, sleeper)
                    for snr in snrs_db:
                        cases.append(Case(source, float(speed), float(snr), role, index, sleeper,
                                          fs_hz, vib, scaled_to_snr(vib, noise, snr)))
            if progress is not None:
                progress(f"{role} {speed:g} km/h seed {index}")
    return cases


def score(case: Case, method: str, vibration: np.ndarray, noise: np.ndarray) -> Score:
    """Correlation of an estimate with the truth (noise on the samples measured)."""
    finite = np.isfinite(case.noise) & np.isfinite(noise)
    return Score(case.source, case.speed_kmh, case.snr_db, case.role, case.seed_index,
                 case.sleeper, method, pearson_correlation(vibration, case.vibration),
                 pearson_correlation(noise[finite], case.noise[finite]))


def baseline_grid() -> dict[str, Callable]:
    """The simple methods over their parameter grids, by name (``separate``-like calls)."""
    from railldv.separation import baselines

    grid: dict[str, Callable] = {"direct": baselines.direct,
                                 "wavelet": baselines.wavelet_denoise}
    for k in (3, 5, 9, 15, 25):
        grid[f"median-{k}"] = partial(baselines.median_filter, kernel_size=k)
    for h in (2, 3, 5):
        grid[f"hampel-{h}"] = partial(baselines.hampel_filter, half_window=h)
    return grid


def run_methods(cases: Iterable[Case], methods: dict[str, Callable], params=None
                ) -> list[Score]:
    """Score every method on every case."""
    out = []
    for case in cases:
        x = case.signal
        for name, fn in methods.items():
            sep = fn(x, case.fs_hz, params)
            out.append(score(case, name, np.asarray(sep.vibration), np.asarray(sep.noise)))
    return out
