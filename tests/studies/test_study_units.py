"""Every column of the study's tables names its unit (issue 14, item 5).

A column is either dimensionless by the list below (identifiers, counts, correlations,
the tuning score) or its quantity ends in a unit suffix, optionally followed by the
statistic taken over sleepers (``cpu_time_s_mean``, ``snr_db_median``, ...).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

#: Quantities without a unit: labels, counts, Pearson correlations, the tuning score (mean
#: of two correlations), the AR order p_A.
DIMENSIONLESS = frozenset({"method", "sweep", "sleeper", "seed", "n_samples", "n_segments",
                           "ar_order", "vibration_corr", "noise_corr", "score"})
#: Unit suffixes of the project (SI inside; speeds in km/h at the interface).
UNIT_SUFFIXES = ("_m_s", "_hz", "_kmh", "_db", "_s", "_m", "_percent")
#: What may follow the quantity's name: the statistic, and Table 1's paper/difference columns.
STATISTICS = ("mean", "std", "median", "paper", "delta")

TABLES = ("separation_performance", "separation_per_sleeper", "tuning", "snr_vs_speed",
          "table1_comparison")


def _quantity(column: str) -> str:
    parts = column.split("_")
    while len(parts) > 1 and parts[-1] in STATISTICS:
        parts.pop()
    return "_".join(parts)


def _unitless(column: str) -> bool:
    quantity = _quantity(column)
    return quantity not in DIMENSIONLESS and not quantity.endswith(UNIT_SUFFIXES)


def test_the_rule_rejects_the_names_of_railldv_0_1():
    for old in ("rms_noise", "rms_vibration_full_mean", "vibration_rms_error_std",
                "snr_db_estimated"):
        assert _unitless(old), old
    for new in ("rms_noise_m_s", "rms_vibration_full_m_s_mean", "cpu_time_s_mean",
                "snr_estimated_db_median", "vibration_corr_mean_paper", "speed_kmh"):
        assert not _unitless(new), new


def test_every_study_table_column_is_dimensionless_or_has_its_unit(quick_study_dir):
    written = sorted(p.stem for p in quick_study_dir.glob("*.csv"))
    assert written == sorted(TABLES)
    offenders = {}
    for name in TABLES:
        csv = pd.read_csv(quick_study_dir / f"{name}.csv")
        parquet = pd.read_parquet(quick_study_dir / f"{name}.parquet")
        assert list(parquet.columns) == list(csv.columns), name
        bad = [c for c in csv.columns if _unitless(c)]
        if bad:
            offenders[name] = bad
    assert not offenders, offenders


def test_the_suffixes_say_the_truth(quick_study_dir):
    """The velocities are in m/s: Eq. 13 on them gives the dB column, and the speckle RMS
    at 4 and 20 km/h is of the order of mm/s (about 0.36 mm/s per km/h, docs/guides/study.md),
    i.e. 1e-4 to 2e-2 m/s: the same numbers in mm/s would be a thousand times larger."""
    snr = pd.read_csv(quick_study_dir / "snr_vs_speed.csv")
    np.testing.assert_allclose(
        snr["snr_db"], 20 * np.log10(snr["rms_vibration_ldv_m_s"] / snr["rms_noise_m_s"]),
        atol=1e-9)
    assert snr["rms_noise_m_s"].between(1e-4, 2e-2).all(), snr["rms_noise_m_s"]
    assert set(snr["speed_kmh"]) == {4.0, 20.0}
