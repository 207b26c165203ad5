"""One study task: one track simulation at one (speed, seed), serving all its sleepers.

For every analysed sleeper the task takes the Eq. 6 fragment, adds its own
speckle-noise realisation, separates the sum with the paper's method (Table 1),
railldv's default (robust) method, the baselines and the tuning sweeps (the paper's),
and returns plain row dictionaries (small, cheap to send back from a worker). Random
streams are keyed by (seed, "speckle", sleeper), so a sleeper sees the same speckle
pattern at every speed (the same surface) and the result does not depend on which
worker ran the task.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from railldv.config import RailLdvConfig
from railldv.metrics import pearson_correlation, rms, rms_error, snr_db
from railldv.studies.settings import StudySettings


@dataclass(frozen=True)
class SpeedTask:
    """Inputs of :func:`run_speed_task` (pickled to workers)."""

    config: RailLdvConfig
    speed_kmh: float
    seed: int
    sleepers: tuple[int, ...]
    settings: StudySettings
    tune: bool


def _scores(vibration: np.ndarray, noise: np.ndarray, est_vibration: np.ndarray,
            est_noise: np.ndarray) -> dict[str, float]:
    return {
        "vibration_corr": pearson_correlation(est_vibration, vibration),
        "noise_corr": pearson_correlation(est_noise, noise),
        "vibration_rms_error_m_s": rms_error(est_vibration, vibration),
        "noise_rms_error_m_s": rms_error(est_noise, noise),
    }


def _method_rows(base: dict[str, Any], vibration, noise, signal, fs_hz, config,
                 baseline_names: tuple[str, ...]) -> tuple[list[dict[str, Any]], Any]:
    from railldv.separation import baselines, separate_paper, separate_robust

    # "separation": the paper's Steps 1-3 (Table 1); "robust": railldv's default beside it
    sep = separate_paper(signal, fs_hz, config.separation)
    rows = [{**base, "method": "separation", **_scores(vibration, noise, sep.vibration,
                                                        sep.noise)}]
    robust = separate_robust(signal, fs_hz, config.separation)
    rows.append({**base, "method": "robust", **_scores(vibration, noise, robust.vibration,
                                                        robust.noise)})
    # "raw": the unseparated signal taken as the estimate of both components (Fig. 7a).
    rows.append({**base, "method": "raw", **_scores(vibration, noise, signal, signal)})
    for name in baseline_names:
        result = baselines.BASELINES[name](signal, fs_hz, config.separation)
        rows.append({**base, "method": name,
                     **_scores(vibration, noise, result.vibration, result.noise)})
    return rows, sep


def _tuning_rows(base: dict[str, Any], vibration, noise, signal, fs_hz, config,
                 settings: StudySettings) -> list[dict[str, Any]]:
    from railldv.separation import separate

    sweeps = [("spike_percent", p, 20) for p in settings.spike_percents]
    sweeps += [("ar_order", 25.0, q) for q in settings.ar_orders]
    rows = []
    for sweep, percent, order in sweeps:
        params = config.separation.model_copy(update={"spike_percent": percent,
                                                      "ar_order": order, "method": "paper"})
        start = time.process_time()
        sep = separate(signal, fs_hz, params)
        cpu = time.process_time() - start
        rows.append({**base, "sweep": sweep, "spike_percent": float(percent),
                     "ar_order": int(order), "cpu_time_s": cpu,
                     **_scores(vibration, noise, sep.vibration, sep.noise)})
    return rows


def _warm_up(fs_hz: float, config: RailLdvConfig) -> None:
    """Compile (or load) the separation kernels so CPU times exclude compilation."""
    from railldv.separation import separate

    t = np.arange(2048) / fs_hz
    x = np.sin(2 * np.pi * 300 * t) * 1e-3
    separate(x, fs_hz, config.separation.model_copy(update={"method": "paper"}))


def run_speed_task(task: SpeedTask) -> dict[str, list[dict[str, Any]]]:
    """Simulate one pass and score every requested sleeper. Returns row lists per table."""
    from railldv import simulate_track
    from railldv.ldv import sleeper_ldv_signal

    config, settings = task.config, task.settings
    run = simulate_track(config, task.speed_kmh, seed=task.seed, sleepers=task.sleepers)
    fs_hz = 1.0 / config.simulation.time_step_s
    if task.tune:
        _warm_up(fs_hz, config)
    half_width = settings.response_half_width_spacings * config.track.sleeper_spacing_m
    out: dict[str, list[dict[str, Any]]] = {"performance": [], "tuning": [], "snr": []}
    for sleeper in task.sleepers:
        ldv = sleeper_ldv_signal(run, sleeper)
        vibration, noise, signal = ldv.vibration, ldv.noise, ldv.signal
        base = {"speed_kmh": task.speed_kmh, "seed": task.seed, "sleeper": sleeper,
                "n_samples": int(vibration.size)}
        rows, sep = _method_rows(base, vibration, noise, signal, fs_hz, config,
                                 settings.baselines)
        out["performance"].extend(rows)
        full = run.response_window(sleeper, half_width).velocity
        out["snr"].append({
            **base,
            "rms_vibration_full_m_s": rms(full),
            "rms_vibration_ldv_m_s": rms(vibration),
            "rms_noise_m_s": rms(noise),
            "snr_db": snr_db(vibration, noise),
            "snr_estimated_db": snr_db(sep.vibration, sep.noise),
        })
        if task.tune:
            out["tuning"].extend(_tuning_rows(base, vibration, noise, signal, fs_hz, config,
                                              settings))
    return out
