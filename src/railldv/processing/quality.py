"""Per-sleeper quality flags of a processed recording.

The bits and their meaning: :class:`railldv.results.schema.QualityFlag`.
"""

from __future__ import annotations

import numpy as np

from railldv.processing.segmentation import SegmentPlan
from railldv.processing.sync import ClockSync
from railldv.results.schema import LOW_SNR_DB, MAX_VIBRATION_SE, QualityFlag

#: Sub-segments of one segment whose mean squares give the standard error of its vibration
#: mean square (:func:`vibration_mean_square_se`).
SE_BATCHES = 8


def near_reference_mask(centre_times_s: np.ndarray, speeds_m_s: np.ndarray,
                        reference_times_s: np.ndarray, sleeper_spacing_m: float) -> np.ndarray:
    """True for sleepers within one spacing of a reference object (times in one clock)."""
    centres = np.asarray(centre_times_s, float)
    refs = np.asarray(reference_times_s, float)
    if refs.size == 0:
        return np.zeros(centres.shape, bool)
    gap_s = np.min(np.abs(centres[:, None] - refs[None, :]), axis=1)
    return gap_s * np.asarray(speeds_m_s, float) <= sleeper_spacing_m


def vibration_mean_square_se(vibration: np.ndarray, n_batches: int = SE_BATCHES) -> float:
    """Relative standard error of the mean square of ``vibration`` by batch means [-].

    The segment is cut into ``n_batches`` consecutive sub-segments of (nearly) equal
    length; with their mean squares m_b, the standard error of the segment's mean square
    relative to it is ``std(m_b, ddof=1) / sqrt(n_batches) / mean(m_b)`` (the batch-means
    estimate of a time average's standard error). It needs no model of the vibration: a
    separated vibration whose energy sits in a few bursts (speckle left in the band) has a
    large one. Batches shorter than the vibration's correlation time are correlated, which
    makes the estimate low (the flag conservative). NaN for fewer than 2 samples per batch
    or a zero vibration.
    """
    v = np.asarray(vibration, float)
    return mean_square_se_of_squares(v * v, n_batches)


def mean_square_se_of_squares(squares: np.ndarray, n_batches: int = SE_BATCHES) -> float:
    """:func:`vibration_mean_square_se` from the squared samples (computed once by a caller
    that also needs their sum, :mod:`railldv.processing.segment_metrics`)."""
    if n_batches < 2 or squares.shape[0] < 2 * n_batches:
        return float("nan")
    # the batches of np.array_split: the first n % n_batches one sample longer
    size, extra = divmod(squares.shape[0], n_batches)
    counts = np.full(n_batches, size)
    counts[:extra] += 1
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    ms = np.add.reduceat(squares, starts) / counts
    mean = ms.sum() / n_batches
    if not mean > 0:
        return float("nan")
    dev = ms - mean
    return float(np.sqrt(dev @ dev / (n_batches - 1) / n_batches) / mean)


def sleeper_flags(plan: SegmentPlan, *, snr_db: np.ndarray | None = None,
                  speed_jump: np.ndarray | None = None, sync: ClockSync | None = None,
                  failed_segments: np.ndarray | None = None,
                  near_reference: np.ndarray | None = None,
                  low_snr_db: float = LOW_SNR_DB, vibration_se: np.ndarray | None = None,
                  max_vibration_se: float = MAX_VIBRATION_SE) -> np.ndarray:
    """Quality mask per sleeper from the segment plan and what the pipeline observed.

    ``LOW_SNR`` is set where ``snr_db`` is below ``low_snr_db`` [dB];
    ``UNCERTAIN_VIBRATION`` where ``vibration_se`` (per sleeper, combined over its
    segments) reaches ``max_vibration_se``.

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
        flags[np.isfinite(snr) & (snr < low_snr_db)] |= QualityFlag.LOW_SNR
    if vibration_se is not None:
        se = np.asarray(vibration_se, float)
        flags[np.isfinite(se) & (se >= max_vibration_se)] |= QualityFlag.UNCERTAIN_VIBRATION
    if near_reference is not None:
        flags[np.asarray(near_reference, bool)] |= QualityFlag.NEAR_REFERENCE
    return flags
