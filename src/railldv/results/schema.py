"""The results schema: per-sleeper columns (units in the names) and the quality flags.

Quality flags, a bit mask stored with every result row:

==== ========================= ==========================================================
bit  flag                      set when
==== ========================= ==========================================================
1    ``EDGE``                  some offset segments fall outside the record; the weights
                               are renormalised over the others
2    ``SHORT_SEGMENT``         the segment (d / v) has fewer samples than the minimum
4    ``SPEED_JUMP``            an adjacent sleeper interval disagrees with its neighbours
                               (camera missed or doubled a sleeper): speed and centre suspect
8    ``SYNC_RESIDUAL``         the recording's clock synchronisation exceeded its tolerance
16   ``SEPARATION_FAILED``     the separation failed on at least one segment (left out)
32   ``NO_RESULT``             no usable segment: the metrics are NaN
64   ``LOW_SNR``               combined SNR below ``process.low_snr_db`` (default
                               :data:`LOW_SNR_DB`, -20 dB: speckle RMS over ten times the
                               vibration's); with the default (robust) separation it does not
                               say the vibration RMS is off (docs/results-store.md)
128  ``NEAR_REFERENCE``        within one sleeper spacing of a reference object (joint,
                               crossing); Section 5.2 leaves such sleepers out
256  ``UNCERTAIN_VIBRATION``   the relative standard error of the separated vibration's
                               mean square (batch means over sub-segments, weighted over the
                               segments) reaches ``process.max_vibration_se`` (default
                               :data:`MAX_VIBRATION_SE`, 0.5): the vibration RMS is likely
                               more than 3 dB off (docs/results-store.md#quality-flags)
==== ========================= ==========================================================
"""

from __future__ import annotations

import enum
from typing import Any

import numpy as np
import pandas as pd

from railldv.errors import StoreError


class QualityFlag(enum.IntFlag):
    """Quality bits of one sleeper's result (see the module docstring)."""

    EDGE = 1
    SHORT_SEGMENT = 2
    SPEED_JUMP = 4
    SYNC_RESIDUAL = 8
    SEPARATION_FAILED = 16
    NO_RESULT = 32
    LOW_SNR = 64
    NEAR_REFERENCE = 128
    UNCERTAIN_VIBRATION = 256


#: Default ``LOW_SNR`` threshold [dB]: below it the speckle-noise RMS is more than ten times
#: the separated vibration's. Set with the paper's separation; with the default robust
#: separation and adaptive weighting it no longer tells which sleepers' vibration RMS is off
#: (``UNCERTAIN_VIBRATION`` does: docs/results-store.md#quality-flags).
LOW_SNR_DB = -20.0

#: Default ``UNCERTAIN_VIBRATION`` threshold: the relative standard error of the vibration's
#: mean square (batch means over sub-segments) at which one standard error below the estimate
#: is half of it, the RMS 3 dB lower: the segment does not fix the RMS to within 3 dB.
MAX_VIBRATION_SE = 0.5


def flag_names(bits: int) -> str:
    """``"EDGE|LOW_SNR"`` for a mask ('' for 0)."""
    return "|".join(f.name for f in QualityFlag if int(bits) & f.value and f.name)


#: Version of the results schema: the columns below, in the database (table
#: ``railldv_schema``) and in the metadata of every ``sleepers.parquet``. A store of an older
#: version is migrated when opened (:data:`COLUMN_RENAMES`, :mod:`railldv.results.database`).
RESULTS_SCHEMA_VERSION = 2

#: The column renames of each schema version, as data: ``{version: {old name: new name}}``;
#: a store at ``version - 1`` becomes ``version`` by these renames. Version 2 gave the
#: velocities their unit (railldv 0.1 wrote ``rms_vibration``, ``rms_noise`` in m/s).
COLUMN_RENAMES: dict[int, dict[str, str]] = {
    2: {"rms_vibration": "rms_vibration_m_s", "rms_noise": "rms_noise_m_s"},
}

#: Result columns and their types (units in the names; velocities in m/s).
SLEEPER_COLUMNS: dict[str, str] = {
    "recording_id": "VARCHAR",
    "sleeper": "INTEGER",  # sleeper number along the run (camera order)
    "time_s": "DOUBLE",  # sleeper-centre time, LDV clock [s]
    "speed_kmh": "DOUBLE",
    "rms_vibration_m_s": "DOUBLE",  # RMS of the separated sleeper vibration [m/s]
    "rms_noise_m_s": "DOUBLE",  # RMS of the separated speckle noise [m/s]
    "snr_db": "DOUBLE",  # Eq. 13 [dB]
    "dominant_frequency_hz": "DOUBLE",
    "flags": "INTEGER",  # QualityFlag bit mask
    "flag_names": "VARCHAR",  # the same, readable: "EDGE|LOW_SNR"
    "n_segments": "INTEGER",  # segments averaged (Section 5.3)
    "segment_duration_s": "DOUBLE",  # d / v
    "position_uncertainty_m": "DOUBLE",  # sigma of the sleeper centre along the track [m]
    "weight_width_m": "DOUBLE",  # sigma of the offset weights used (0: centre only) [m]
    "chainage_m": "DOUBLE",  # position of the sleeper along the line (NaN: not given) [m]
    # Confidence of the sleeper's passage found in the LDV signal (camera-free
    # detection; with a camera, of the LDV passage matched to it; NaN: none) [0-1].
    "passage_confidence": "DOUBLE",
}
#: Columns added after the first stores were written: a store lacking them gains them
#: (NaN), and so does a table read from files written before.
ADDED_COLUMNS: tuple[str, ...] = ("position_uncertainty_m", "weight_width_m", "chainage_m",
                                  "passage_confidence")


def renames_since(version: int) -> dict[str, str]:
    """Old column name -> current name for a store written at schema ``version``."""
    out: dict[str, str] = {}
    for step in range(version + 1, RESULTS_SCHEMA_VERSION + 1):
        for old, new in COLUMN_RENAMES.get(step, {}).items():
            first = next((k for k, v in out.items() if v == old), old)
            out[first] = new
    return out


def sleeper_table(recording_id: str, sleeper: Any, *, time_s: Any, speed_kmh: Any,
                  rms_vibration_m_s: Any, rms_noise_m_s: Any, snr_db: Any,
                  dominant_frequency_hz: Any, flags: Any, n_segments: Any,
                  segment_duration_s: Any, position_uncertainty_m: Any = np.nan,
                  weight_width_m: Any = np.nan, chainage_m: Any = np.nan,
                  passage_confidence: Any = np.nan) -> pd.DataFrame:
    """Build a validated results table for one recording from per-sleeper arrays.

    ``position_uncertainty_m``, ``weight_width_m``, ``chainage_m`` and
    ``passage_confidence`` may be scalars (NaN: unknown), repeated over the sleepers.
    """
    columns = {"sleeper": sleeper, "time_s": time_s, "speed_kmh": speed_kmh,
               "rms_vibration_m_s": rms_vibration_m_s, "rms_noise_m_s": rms_noise_m_s,
               "snr_db": snr_db,
               "dominant_frequency_hz": dominant_frequency_hz, "flags": flags,
               "n_segments": n_segments, "segment_duration_s": segment_duration_s}
    arrays = {k: np.atleast_1d(np.asarray(v)) for k, v in columns.items()}
    n = len(arrays["sleeper"])
    for key, value in (("position_uncertainty_m", position_uncertainty_m),
                       ("weight_width_m", weight_width_m), ("chainage_m", chainage_m),
                       ("passage_confidence", passage_confidence)):
        arrays[key] = np.broadcast_to(np.asarray(value, float), (n,)).copy()
    lengths = {k: len(v) for k, v in arrays.items()}
    if len(set(lengths.values())) != 1:
        raise StoreError(f"result columns have different lengths: {lengths}")
    frame = pd.DataFrame({"recording_id": recording_id, **arrays})
    # One string per distinct mask, shared by its rows (not one string object per sleeper).
    names = {int(b): flag_names(b) for b in np.unique(arrays["flags"])}
    frame["flag_names"] = [names[b] for b in arrays["flags"].tolist()]
    return check_sleeper_table(frame)


def check_sleeper_table(frame: pd.DataFrame) -> pd.DataFrame:
    """Check columns, one recording, unique sleepers; return it in canonical column order."""
    if any(c not in frame.columns for c in ADDED_COLUMNS):
        frame = frame.assign(**{c: np.nan for c in ADDED_COLUMNS if c not in frame.columns})
    missing = [c for c in SLEEPER_COLUMNS if c not in frame.columns]
    if missing:
        raise StoreError(f"results table lacks columns {missing}")
    ids = frame["recording_id"].unique()
    if len(ids) != 1 or not str(ids[0]).strip():
        raise StoreError(f"results table must hold exactly one recording_id, has {list(ids)}")
    if frame["sleeper"].duplicated().any():
        raise StoreError(f"recording {ids[0]!r}: sleeper numbers repeat")
    out = frame[list(SLEEPER_COLUMNS)].copy()
    for col in ("sleeper", "flags", "n_segments"):
        out[col] = out[col].astype(np.int64)
    return out


def band_column(lo_hz: float, hi_hz: float) -> str:
    """Column name of one spectral band level: ``band_80_127hz_db``."""
    return f"band_{lo_hz:.0f}_{hi_hz:.0f}hz_db"


def spectral_feature_table(recording_id: str, sleeper: Any, edges_hz: Any, band_db: Any,
                           centroid_hz: Any) -> pd.DataFrame:
    """Per-sleeper spectral features of the separated band: ``spectral_features.parquet``.

    Columns: ``recording_id``, ``sleeper``, ``centroid_hz`` and one ``band_<lo>_<hi>hz_db``
    per band (mean power of x1 in the band, dB re 1 (m/s)^2).
    """
    edges = np.asarray(edges_hz, float)
    levels = np.atleast_2d(np.asarray(band_db, float))
    frame = pd.DataFrame({"recording_id": recording_id,
                          "sleeper": np.asarray(sleeper, np.int64),
                          "centroid_hz": np.asarray(centroid_hz, float)})
    for b in range(edges.size - 1):
        frame[band_column(edges[b], edges[b + 1])] = levels[:, b]
    return frame
