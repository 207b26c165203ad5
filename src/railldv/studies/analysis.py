"""Aggregation of per-sleeper study rows into the paper's tables and the optimal speed.

Pure functions on pandas tables, so they are tested on constructed data and
reused by reports. Standard deviations are sample standard deviations
(``ddof=1``) over sleepers (and seeds); with a single sleeper they are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from railldv.errors import InvalidParameterError
from railldv.rng import generator

METRICS = ("vibration_corr", "noise_corr", "vibration_rms_error_m_s", "noise_rms_error_m_s")


@dataclass(frozen=True)
class Recommendation:
    """The tuned separation setting (Fig. 7): best score within the CPU budget."""

    spike_percent: float  # P [%]
    ar_order: int  # p_A
    score: float  # mean of the vibration and noise correlations
    cpu_time_s: float
    budget_s: float
    reference_score: float  # the paper's P = 25 %, p_A = 20
    score_tolerance: float


@dataclass(frozen=True)
class LinearFit:
    """Least-squares line y = intercept + slope x, its R² and the number of points."""

    intercept: float
    slope: float
    r2: float
    n_points: int


@dataclass(frozen=True)
class SnrExtrema:
    """Speeds of the interior local minima and maxima of the median SNR [km/h]."""

    minima_kmh: tuple[float, ...]
    maxima_kmh: tuple[float, ...]


@dataclass(frozen=True)
class OptimalSpeed:
    """Speed of the highest median SNR with its bootstrap band."""

    optimal_speed_kmh: float
    median_snr_db: float
    band_low_kmh: float
    band_high_kmh: float
    band_level: float  # central share of the bootstrap speeds in the band
    bootstrap_share_at_optimum: float


@dataclass(frozen=True)
class RecoveryPeak:
    """The highest median SNR above the first low-speed dip."""

    minimum_kmh: float
    peak_kmh: float
    peak_db: float


def performance_table(rows: pd.DataFrame) -> pd.DataFrame:
    """Table 1 per method: mean and std over sleepers of correlations and RMS errors.

    ``rows`` has one row per (speed_kmh, seed, sleeper, method) with the
    columns of :data:`METRICS`.
    """
    grouped = rows.groupby(["method", "speed_kmh"], sort=True)
    out = grouped[list(METRICS)].agg(["mean", "std"])
    out.columns = [f"{metric}_{stat}" for metric, stat in out.columns]
    out["n_segments"] = grouped.size()
    out = out.reset_index()
    first = ["speed_kmh", "method"]
    return out[first + [c for c in out.columns if c not in first]]


def compare_with_paper(performance: pd.DataFrame, paper: pd.DataFrame) -> pd.DataFrame:
    """Our separation rows beside the paper's Table 1 at the speeds both have."""
    ours = performance[performance["method"] == "separation"]
    cols = ["vibration_corr_mean", "vibration_corr_std", "noise_corr_mean", "noise_corr_std"]
    merged = ours[["speed_kmh", *cols]].merge(
        paper[["speed_kmh", *cols]], on="speed_kmh", suffixes=("", "_paper")
    )
    merged["vibration_corr_delta"] = merged["vibration_corr_mean"] - merged[
        "vibration_corr_mean_paper"
    ]
    merged["noise_corr_delta"] = merged["noise_corr_mean"] - merged["noise_corr_mean_paper"]
    return merged


def tuning_table(rows: pd.DataFrame) -> pd.DataFrame:
    """Mean over speeds and sleepers per swept setting (Fig. 7).

    ``rows`` has columns sweep ("spike_percent" or "ar_order"), spike_percent,
    ar_order, the :data:`METRICS` and cpu_time_s (per segment).
    """
    keys = ["sweep", "spike_percent", "ar_order"]
    grouped = rows.groupby(keys, sort=True)
    out = grouped[[*METRICS, "cpu_time_s"]].mean()
    out = out.add_suffix("_mean")
    stds = grouped[["vibration_corr", "noise_corr"]].std().add_suffix("_std")
    out = out.join(stds).reset_index()
    out["score"] = 0.5 * (out["vibration_corr_mean"] + out["noise_corr_mean"])
    return out


def recommend_setting(
    tuning: pd.DataFrame, *, budget_factor: float, reference: tuple[float, int] = (25.0, 20),
    score_tolerance: float = 0.002,
) -> Recommendation:
    """Best-scoring (spike_percent, ar_order) within a CPU budget.

    The score is the mean of the vibration and noise correlations; the budget
    is ``budget_factor`` times the CPU time of the ``reference`` setting (the
    paper's P = 25 %, p_A = 20). Among affordable settings scoring within
    ``score_tolerance`` of the best affordable one, the cheapest is chosen
    (differences that small are below the sleeper-to-sleeper scatter).
    Returns the setting, its score and cost.
    """
    ref = tuning[(tuning["spike_percent"] == reference[0]) & (tuning["ar_order"] == reference[1])]
    if ref.empty:
        raise InvalidParameterError(
            "the tuning sweeps must include the paper's setting P = 25 %, p_A = 20"
        )
    budget = budget_factor * float(ref["cpu_time_s_mean"].iloc[0])
    affordable = tuning[tuning["cpu_time_s_mean"] <= budget]
    near_best = affordable[affordable["score"] >= affordable["score"].max() - score_tolerance]
    best = near_best.loc[near_best["cpu_time_s_mean"].idxmin()]
    return Recommendation(
        spike_percent=float(best["spike_percent"]), ar_order=int(best["ar_order"]),
        score=float(best["score"]), cpu_time_s=float(best["cpu_time_s_mean"]),
        budget_s=budget, reference_score=float(ref["score"].iloc[0]),
        score_tolerance=score_tolerance)


def snr_summary(rows: pd.DataFrame) -> pd.DataFrame:
    """Per speed: mean, std and median over sleepers of the Fig. 11a quantities."""
    quantities = ["rms_vibration_full_m_s", "rms_vibration_ldv_m_s", "rms_noise_m_s", "snr_db",
                  "snr_estimated_db"]
    grouped = rows.groupby("speed_kmh", sort=True)[quantities]
    out = grouped.agg(["mean", "std", "median"])
    out.columns = [f"{q}_{s}" for q, s in out.columns]
    return out.reset_index()


def linear_fit(x: np.ndarray, y: np.ndarray) -> LinearFit:
    """Least-squares line y = a + b x with its coefficient of determination R²."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.size < 2:
        raise InvalidParameterError("a linear fit needs at least two speeds")
    slope, intercept = np.polyfit(x, y, 1)
    residual = y - (intercept + slope * x)
    total = np.sum((y - y.mean()) ** 2)
    r2 = 1.0 - np.sum(residual**2) / total if total > 0 else 1.0
    return LinearFit(intercept=float(intercept), slope=float(slope), r2=float(r2),
                     n_points=int(x.size))


def local_extrema(speeds: np.ndarray, values: np.ndarray) -> SnrExtrema:
    """Speeds of interior local minima and maxima of ``values`` (plateaus count once)."""
    speeds = np.asarray(speeds, float)
    values = np.asarray(values, float)
    minima, maxima = [], []
    for k in range(1, len(values) - 1):
        if values[k] < values[k - 1] and values[k] <= values[k + 1]:
            minima.append(float(speeds[k]))
        if values[k] > values[k - 1] and values[k] >= values[k + 1]:
            maxima.append(float(speeds[k]))
    return SnrExtrema(minima_kmh=tuple(minima), maxima_kmh=tuple(maxima))


def optimal_speed(
    rows: pd.DataFrame, *, column: str = "snr_db", n_boot: int = 1000, seed: int = 0,
    level: float = 0.9,
) -> OptimalSpeed:
    """Speed of the highest median SNR, with a bootstrap band over sleepers and seeds.

    Each bootstrap sample resamples, independently at every speed, the
    per-sleeper (and per-seed) rows with replacement and takes the speed of
    the highest median; the band is the central ``level`` interval of those
    speeds.
    """
    speeds = np.array(sorted(rows["speed_kmh"].unique()), float)
    if speeds.size == 0:
        raise InvalidParameterError("no SNR rows to choose an optimal speed from")
    groups = [rows.loc[rows["speed_kmh"] == v, column].to_numpy(float) for v in speeds]
    medians = np.array([np.median(g) for g in groups])
    best = float(speeds[int(np.argmax(medians))])
    rng = generator(seed, "optimal-speed-bootstrap")
    picks = np.empty(n_boot)
    for b in range(n_boot):
        boot = [np.median(g[rng.integers(0, g.size, g.size)]) for g in groups]
        picks[b] = speeds[int(np.argmax(boot))]
    lo, hi = np.quantile(picks, [(1 - level) / 2, (1 + level) / 2])
    return OptimalSpeed(
        optimal_speed_kmh=best, median_snr_db=float(medians.max()), band_low_kmh=float(lo),
        band_high_kmh=float(hi), band_level=level,
        bootstrap_share_at_optimum=float(np.mean(picks == best)))


def recovery_peak(summary: pd.DataFrame, column: str = "snr_db_median") -> RecoveryPeak | None:
    """The highest SNR above the first interior local minimum (the paper's 10-15 km/h peak).

    At very low speed the SNR can be highest simply because the speckle noise
    is smallest there; a campaign usually runs faster, so the speed where the
    SNR recovers to its best after the low-speed dip is the practical optimum.
    None when the curve has no interior minimum.
    """
    speeds = summary["speed_kmh"].to_numpy(float)
    values = summary[column].to_numpy(float)
    minima = local_extrema(speeds, values).minima_kmh
    if not minima:
        return None
    above = speeds > minima[0]
    k = int(np.argmax(np.where(above, values, -np.inf)))
    return RecoveryPeak(minimum_kmh=minima[0], peak_kmh=float(speeds[k]),
                        peak_db=float(values[k]))
