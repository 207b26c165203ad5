"""Synthetic per-sleeper results with a known truth, for the condition tests."""

from __future__ import annotations

import numpy as np
import pandas as pd

from railldv.condition.inputs import RunResults

BANDS = ("band_80_111hz_db", "band_111_155hz_db", "band_155_216hz_db", "band_216_300hz_db")


def line_truth(n: int, seed: int, scatter_db: float = 1.0) -> dict[str, np.ndarray]:
    """The line's own sleeper-to-sleeper scatter (the same in every run)."""
    rng = np.random.default_rng([seed, 1])
    return {"level_db": -60 + scatter_db * rng.standard_normal(n),
            "log_f": np.log(150.0) + 0.05 * rng.standard_normal(n),
            "bands": 1.0 * rng.standard_normal((n, len(BANDS)))}


def run_table(truth: dict[str, np.ndarray], seed: int, *, noise_db: float = 1.0,
              snr_db: np.ndarray | float = -15.0, speed_kmh: np.ndarray | float = 20.0,
              speed_exponent: float = 1.0, recording_id: str | None = None,
              ) -> pd.DataFrame:
    """One run's sleepers table (and spectral columns) over the line ``truth``.

    The measurement noise of each sleeper scales as 10^(-(snr - mean snr) / 20): a sleeper
    measured at lower SNR scatters more. Levels grow as speed^speed_exponent.
    """
    rng = np.random.default_rng([seed, 2])
    n = truth["level_db"].size
    snr = np.broadcast_to(np.asarray(snr_db, float), (n,)).copy()
    speed = np.broadcast_to(np.asarray(speed_kmh, float), (n,)).copy()
    grow = 10 ** (-(snr - np.median(snr)) / 20)
    level = (truth["level_db"] + 20 * speed_exponent * np.log10(speed / 20.0)
             + noise_db * grow * rng.standard_normal(n))
    log_f = truth["log_f"] + 0.05 * grow * rng.standard_normal(n)
    bands = truth["bands"] + noise_db * grow[:, None] * rng.standard_normal((n, len(BANDS)))
    frame = pd.DataFrame({
        "recording_id": recording_id or f"run{seed}", "sleeper": np.arange(n),
        "time_s": np.arange(n) * 0.1, "speed_kmh": speed,
        "rms_vibration_m_s": 10 ** (level / 20), "rms_noise_m_s": 10 ** ((level - snr) / 20),
        "snr_db": snr, "dominant_frequency_hz": np.exp(log_f), "flags": 0, "flag_names": "",
        "n_segments": 9, "segment_duration_s": 0.04,
        "centroid_hz": np.exp(log_f) * 1.05})
    for k, name in enumerate(BANDS):
        frame[name] = level - 3.0 * k + bands[:, k]
    return frame


def run_results(frame: pd.DataFrame, spacing_m: float = 0.6) -> RunResults:
    from railldv.condition import run_from_tables

    spectral = frame[["sleeper", "centroid_hz", *BANDS]]
    return run_from_tables(frame.drop(columns=["centroid_hz", *BANDS]), spacing_m, spectral)
