"""Processing of recordings: compute only, typed results, no files written.

Per recording::

    rec = read_recording(path)                                   # railldv.io, validated, lazy
    sync = synchronise(rec.camera_reference_times_s, rec.ldv_reference_times_s)
    centres = sync.camera_to_ldv(rec.camera_sleeper_times_s)     # LDV clock
    speeds = sleeper_speeds_m_s(centres, rec.track.sleeper_spacing_m)
    plan = plan_segments(centres, speeds, fs_hz=rec.ldv_velocity.fs_hz,
                         n_samples=rec.ldv_velocity.n_samples, t0_s=rec.ldv_velocity.t0_s,
                         sleeper_width_m=rec.track.sleeper_width_m,
                         sleeper_spacing_m=rec.track.sleeper_spacing_m)
    for i in range(plan.n_sleepers):
        for k, weight, samples in iter_sleeper_segments(rec.ldv_velocity, plan, i):
            ...                                                  # separate each segment
    metrics = combine_segment_results(plan.weights, rms_vib, rms_noise)

Without a camera (``rec.has_camera`` False) the centres and speeds come from the LDV
signal itself::

    found = find_passages(rec.ldv_velocity, rec.track.sleeper_spacing_m,
                          rec.track.sleeper_width_m, signal_level=rec.signal_level)
    centres, speeds = found.centre_times_s, found.speeds_m_s  # and found.confidence

:func:`process_recording` does all of it (in blocks of sleepers on any
:class:`~railldv.parallel.Execution`) and returns a :class:`RecordingResult`;
writing it to disk is :mod:`railldv.runs`.
"""

from railldv.processing.agreement import PassageAgreement, compare_passages
from railldv.processing.lab import sleeper_times_from_encoder, spot_position_m
from railldv.processing.passages import (
    SleeperPassages,
    find_passages,
)
from railldv.processing.pipeline import RecordingResult, process_recording
from railldv.processing.segmentation import (
    SegmentPlan,
    SleeperMetrics,
    combine_segment_results,
    combine_weighted,
    gaussian_weights,
    iter_sleeper_segments,
    plan_centre_segments,
    plan_segments,
    segment_offsets_m,
    snr_db,
)
from railldv.processing.speed import interval_outliers, sleeper_speeds_kmh, sleeper_speeds_m_s
from railldv.processing.sync import ClockSync, SyncWarning, synchronise

__all__ = [
    "ClockSync",
    "PassageAgreement",
    "RecordingResult",
    "SegmentPlan",
    "SleeperMetrics",
    "SleeperPassages",
    "SyncWarning",
    "combine_segment_results",
    "combine_weighted",
    "compare_passages",
    "find_passages",
    "gaussian_weights",
    "interval_outliers",
    "iter_sleeper_segments",
    "plan_centre_segments",
    "plan_segments",
    "process_recording",
    "segment_offsets_m",
    "sleeper_speeds_kmh",
    "sleeper_speeds_m_s",
    "sleeper_times_from_encoder",
    "snr_db",
    "spot_position_m",
    "synchronise",
]
