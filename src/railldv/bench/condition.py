"""Sleeper condition (``railldv assess``): sleeper positions per second, 10 000 x 2 runs.

Rows: the assessment itself (:func:`railldv.condition.assess_runs`: features, speed fit,
neighbourhood medians, calibration, runs combined, reasons) and ``railldv assess`` end to
end (two results stores read, assessed, the tables, two figures, the report and the
condition tables written). Baseline: the naive band-RMS z-score of the same runs
(pandas, per run, then averaged by sleeper), the least any assessment has to do.
The per-sleeper results are synthetic (a sound line with measurement noise), in the
store layout ``railldv process`` writes (spectral and passage features included).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from railldv.bench import BenchRow, best_time

BANDS = ("band_80_111hz_db", "band_111_155hz_db", "band_155_216hz_db", "band_216_300hz_db")


def _frame(n: int, seed: int) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    level = -60 + rng.standard_normal(n)
    frame = pd.DataFrame({
        "recording_id": f"bench-{seed}", "sleeper": np.arange(n), "time_s": 0.03 * np.arange(n),
        "speed_kmh": 20 + 2 * np.sin(np.arange(n) / 500), "rms_vibration_m_s": 10 ** (level / 20),
        "rms_noise_m_s": 10 ** ((level + 18) / 20), "snr_db": -18 + rng.standard_normal(n),
        "dominant_frequency_hz": 150 * np.exp(0.1 * rng.standard_normal(n)), "flags": 0,
        "flag_names": "", "n_segments": 9, "segment_duration_s": 0.04,
        "centroid_hz": 160 * np.exp(0.05 * rng.standard_normal(n))})
    for k, band in enumerate(BANDS):
        frame[band] = level - 3 * k + rng.standard_normal(n)
        frame[band.replace("band_", "ldv_")] = level - 20 - 3 * k + rng.standard_normal(n)
        frame[band.replace("band_", "on_")] = level - 18 - 3 * k + rng.standard_normal(n)
        frame[band.replace("band_", "off_")] = level - 22 - 3 * k + rng.standard_normal(n)
    frame["on_mean_velocity_m_s"] = 1.2e-3 + 0.2e-3 * rng.standard_normal(n)
    return frame


def _write_store(folder: Path, frame: pd.DataFrame) -> None:
    from railldv.config import load_config
    from railldv.fileio import write_table
    from railldv.results import run_info, store_results, write_sleeper_files
    from railldv.results.schema import check_sleeper_table

    sleepers = check_sleeper_table(frame)
    sub = folder / "rec"
    run = run_info(sleepers, source_path="bench", config_toml=load_config("ballasted").to_toml(),
                   folder=sub.name)
    write_sleeper_files(sub, sleepers, run)
    write_table(frame[["recording_id", "sleeper", "centroid_hz", *BANDS]], sub,
                "spectral_features")
    write_table(frame[["recording_id", "sleeper",
                       *(b.replace("band_", p) for b in BANDS for p in ("ldv_", "on_", "off_")),
                       "on_mean_velocity_m_s"]],
                sub, "passage_features")
    store_results(folder / "railldv.duckdb", sleepers, run)


def _naive(frames: list[pd.DataFrame]) -> pd.Series:
    z = [(f["rms_vibration_m_s"] - f["rms_vibration_m_s"].mean()) / f["rms_vibration_m_s"].std()
         for f in frames]
    both = pd.concat([pd.DataFrame({"sleeper": f["sleeper"], "z": zi})
                      for f, zi in zip(frames, z, strict=True)])
    return both.groupby("sleeper")["z"].mean().abs()


def run(quick: bool = False) -> list[BenchRow]:
    from railldv.condition import assess_runs, load_store, run_from_tables
    from railldv.report.condition import write_condition

    n = 2_000 if quick else 10_000
    frames = [_frame(n, seed) for seed in (1, 2)]
    runs = [run_from_tables(f.drop(columns=["centroid_hz", *BANDS]), 0.6,
                            f[["sleeper", "centroid_hz", *BANDS]]) for f in frames]
    rows = []
    t_naive = best_time(lambda: _naive(frames), repeat=3)
    t_assess = best_time(lambda: assess_runs(runs), repeat=3)
    rows.append(BenchRow("condition", f"assess_runs, {n} sleepers x 2 runs", n / t_assess,
                         "sleepers/s", n / t_naive, "naive band-RMS z-score (pandas)",
                         seconds=t_assess))
    with tempfile.TemporaryDirectory() as tmp:
        stores = [Path(tmp) / f"store{k}" for k in (1, 2)]
        for store, frame in zip(stores, frames, strict=True):
            _write_store(store, frame)

        def end_to_end() -> None:
            loaded = [r for s in stores for r in load_store(s)]
            write_condition(assess_runs(loaded), Path(tmp) / "out",
                            [s / "railldv.duckdb" for s in stores])

        end_to_end()  # warm-up: imports, matplotlib fonts
        start = time.perf_counter()
        end_to_end()
        t_end = time.perf_counter() - start
    rows.append(BenchRow("condition", f"railldv assess end to end, {n} sleepers x 2 runs",
                         n / t_end, "sleepers/s", n / t_naive,
                         "naive band-RMS z-score (pandas)", seconds=t_end,
                         notes="read 2 stores, assess, write CSV/Parquet, 2 figures, report, "
                               "condition tables"))
    return rows
