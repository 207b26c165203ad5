"""Step 6 for any run of consecutive sleepers: weighted metrics, flags, the results rows.

:func:`sleeper_rows` is the one computation of a recording's result rows, used for the
whole recording at once (:func:`railldv.processing.pipeline.combine_blocks`) and block
by block as the blocks arrive (:mod:`railldv.runs.stream`); every quantity of a row
depends on its own sleeper only, so both give the same rows.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from railldv.processing.quality import sleeper_flags
from railldv.processing.segmentation import combine_segment_results, combine_weighted
from railldv.results import sleeper_table
from railldv.units import KMH_PER_MS

if TYPE_CHECKING:
    from railldv.processing.pipeline import PreparedRecording


def sleeper_rows(prep: PreparedRecording, first_sleeper: int, rms_vibration: np.ndarray,
                 rms_noise: np.ndarray, failed: np.ndarray,
                 dominant_hz: np.ndarray, *, vibration_se: np.ndarray) -> pd.DataFrame:
    """The results rows of sleepers ``first_sleeper ...`` from their per-segment metrics.

    The arrays have one row per sleeper ((n, n_offsets), ``dominant_hz`` (n,)).
    ``vibration_se`` (per segment) is combined with the offset weights like the RMS
    values: the weighted mean of the segments' standard errors, an upper bound of the
    combined RMS's (reached when the overlapping segments' errors are fully correlated).
    """
    rows = slice(first_sleeper, first_sleeper + len(dominant_hz))
    plan = prep.plan.rows(rows)
    metrics = combine_segment_results(plan.weights, rms_vibration, rms_noise)
    flags = sleeper_flags(plan, snr_db=metrics.snr_db, speed_jump=prep.speed_jump[rows],
                          sync=prep.sync, failed_segments=failed,
                          near_reference=prep.near_reference[rows],
                          low_snr_db=prep.low_snr_db,
                          vibration_se=combine_weighted(plan.weights, vibration_se),
                          max_vibration_se=prep.max_vibration_se)
    return sleeper_table(
        prep.recording_id, np.arange(rows.start, rows.stop), time_s=prep.centre_times_s[rows],
        speed_kmh=prep.speeds_m_s[rows] * KMH_PER_MS, rms_vibration_m_s=metrics.rms_vibration,
        rms_noise_m_s=metrics.rms_noise, snr_db=metrics.snr_db, dominant_frequency_hz=dominant_hz,
        flags=flags, n_segments=metrics.n_segments,
        segment_duration_s=plan.segment_duration_s,
        position_uncertainty_m=prep.position_sigma_m[rows], weight_width_m=plan.weight_sigma_m,
        chainage_m=prep.chainage_m[rows],
        passage_confidence=(prep.centres.passage_confidence[rows] if prep.centres is not None
                            else np.nan))
