"""The results schema: per-sleeper columns (units in the names) and the quality flags.

Quality flags, a bit mask stored with every result row:

==== ===================== ==========================================================
bit  flag                  set when
==== ===================== ==========================================================
1    ``EDGE``              some offset segments fall outside the record; the weights
                           are renormalised over the others
2    ``SHORT_SEGMENT``     the segment (d / v) has fewer samples than the minimum
4    ``SPEED_JUMP``        an adjacent sleeper interval disagrees with its neighbours
                           (camera missed or doubled a sleeper): speed and centre suspect
8    ``SYNC_RESIDUAL``     the recording's clock synchronisation exceeded its tolerance
16   ``SEPARATION_FAILED`` the separation failed on at least one segment (left out)
32   ``NO_RESULT``         no usable segment: the metrics are NaN
64   ``LOW_SNR``           combined SNR below 0 dB: noise dominates
128  ``NEAR_REFERENCE``    within one sleeper spacing of a reference object (joint,
                           crossing); Section 5.2 leaves such sleepers out
==== ===================== ==========================================================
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


def flag_names(bits: int) -> str:
    """``"EDGE|LOW_SNR"`` for a mask ('' for 0)."""
    return "|".join(f.name for f in QualityFlag if int(bits) & f.value and f.name)


#: Result columns and their types (units in the names; velocities in m/s).
SLEEPER_COLUMNS: dict[str, str] = {
    "recording_id": "VARCHAR",
    "sleeper": "INTEGER",  # sleeper number along the run (camera order)
    "time_s": "DOUBLE",  # sleeper-centre time, LDV clock [s]
    "speed_kmh": "DOUBLE",
    "rms_vibration": "DOUBLE",  # RMS of the separated sleeper vibration [m/s]
    "rms_noise": "DOUBLE",  # RMS of the separated speckle noise [m/s]
    "snr_db": "DOUBLE",  # Eq. 13 [dB]
    "dominant_frequency_hz": "DOUBLE",
    "flags": "INTEGER",  # QualityFlag bit mask
    "flag_names": "VARCHAR",  # the same, readable: "EDGE|LOW_SNR"
    "n_segments": "INTEGER",  # segments averaged (Section 5.3)
    "segment_duration_s": "DOUBLE",  # d / v
    # Confidence of the sleeper's passage found in the LDV signal (camera-free
    # detection; with a camera, of the LDV passage matched to it; NaN: none) [0-1].
    "passage_confidence": "DOUBLE",
}
#: Columns added after results were first stored: filled with NaN when a table lacks them.
LATER_COLUMNS: tuple[str, ...] = ("passage_confidence",)

def sleeper_table(recording_id: str, sleeper: Any, *, time_s: Any, speed_kmh: Any,
                  rms_vibration: Any, rms_noise: Any, snr_db: Any,
                  dominant_frequency_hz: Any, flags: Any, n_segments: Any,
                  segment_duration_s: Any, passage_confidence: Any = None) -> pd.DataFrame:
    """Build a validated results table for one recording from per-sleeper arrays."""
    columns = {"sleeper": sleeper, "time_s": time_s, "speed_kmh": speed_kmh,
               "rms_vibration": rms_vibration, "rms_noise": rms_noise, "snr_db": snr_db,
               "dominant_frequency_hz": dominant_frequency_hz, "flags": flags,
               "n_segments": n_segments, "segment_duration_s": segment_duration_s,
               "passage_confidence": (np.full(np.size(sleeper), np.nan)
                                      if passage_confidence is None else passage_confidence)}
    arrays = {k: np.atleast_1d(np.asarray(v)) for k, v in columns.items()}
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
    if any(c not in frame.columns for c in LATER_COLUMNS):
        frame = frame.assign(**{c: np.nan for c in LATER_COLUMNS if c not in frame.columns})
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
