"""Per-sleeper quality flags: a bit mask stored with every result row.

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

import numpy as np

from railldv.recordings.segmentation import SegmentPlan
from railldv.recordings.sync import ClockSync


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


def near_reference_mask(centre_times_s: np.ndarray, speeds_m_s: np.ndarray,
                        reference_times_s: np.ndarray, sleeper_spacing_m: float) -> np.ndarray:
    """True for sleepers within one spacing of a reference object (times in one clock)."""
    centres = np.asarray(centre_times_s, float)
    refs = np.asarray(reference_times_s, float)
    if refs.size == 0:
        return np.zeros(centres.shape, bool)
    gap_s = np.min(np.abs(centres[:, None] - refs[None, :]), axis=1)
    return gap_s * np.asarray(speeds_m_s, float) <= sleeper_spacing_m


def sleeper_flags(plan: SegmentPlan, *, snr_db: np.ndarray | None = None,
                  speed_jump: np.ndarray | None = None, sync: ClockSync | None = None,
                  failed_segments: np.ndarray | None = None,
                  near_reference: np.ndarray | None = None) -> np.ndarray:
    """Quality mask per sleeper from the segment plan and what the pipeline observed.

    ``failed_segments`` is (n_sleepers, n_offsets) bool: separation raised or
    gave non-finite metrics on that segment.
    """
    n = plan.n_sleepers
    flags = np.zeros(n, np.int64)
    flags[plan.truncated] |= QualityFlag.EDGE
    flags[plan.short] |= QualityFlag.SHORT_SEGMENT
    usable = plan.valid.copy()
    if failed_segments is not None:
        failed = np.asarray(failed_segments, bool) & plan.valid
        flags[failed.any(axis=1)] |= QualityFlag.SEPARATION_FAILED
        usable &= ~failed
    flags[~usable.any(axis=1)] |= QualityFlag.NO_RESULT
    if speed_jump is not None:
        flags[np.asarray(speed_jump, bool)] |= QualityFlag.SPEED_JUMP
    if sync is not None and sync.exceeds_tolerance:
        flags |= QualityFlag.SYNC_RESIDUAL
    if snr_db is not None:
        snr = np.asarray(snr_db, float)
        flags[np.isfinite(snr) & (snr < 0)] |= QualityFlag.LOW_SNR
    if near_reference is not None:
        flags[np.asarray(near_reference, bool)] |= QualityFlag.NEAR_REFERENCE
    return flags
