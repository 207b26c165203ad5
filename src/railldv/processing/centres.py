"""Where each sleeper's centre time (LDV clock) and speed come from: camera or LDV signal.

- **camera** (field): the camera's sleeper times through the clock fit from the
  reference objects (:func:`railldv.processing.sync.synchronise`); speeds from
  successive centres and d_s;
- **encoder** (laboratory): the times recomputed from ``/encoder/angle_rad``;
- **ldv** (camera-free): the sleeper passages found in the LDV channel itself
  (:func:`railldv.processing.passages.find_passages`), with a confidence per sleeper.

``process.sleeper_source = "auto"`` uses the camera when the recording has one
and the LDV signal otherwise. With a camera and ``process.passage_check`` the
camera-free detection runs as well and :class:`SleeperCentres` carries its
agreement with the camera (both are reported). With the adaptive weighting
(``process.fuse_passages``, the default) each camera centre is then combined
with its LDV-found passage by inverse variance (:func:`fused_with_passages`):
at 4 ms of camera jitter the detector's centres (about 0.7 ms) are the better
estimate, and the fused uncertainty sets the weight width.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from railldv.errors import InputSignalError, RecordingError
from railldv.processing.agreement import PassageAgreement, compare_passages
from railldv.processing.lab import lab_centre_times
from railldv.processing.options import ProcessOptions
from railldv.processing.passages import (
    SleeperPassages,
    find_passages,
)
from railldv.processing.speed import sleeper_speeds_m_s
from railldv.processing.summary import PassageSummary
from railldv.processing.sync import ClockSync, SyncWarning, synchronise
from railldv.processing.uncertainty import (
    FusedCentres,
    camera_jitter_s,
    camera_time_sigma_s,
    fuse_centre_times,
    sequence_outliers,
)
from railldv.recording import Recording


@dataclass(frozen=True, eq=False)
class SleeperCentres:
    """Centres [s, LDV clock] and speeds [m/s] used, and the camera-free detection's outcome.

    ``passage_confidence`` is, per sleeper used, the confidence of the LDV-found
    passage (matched to the camera's sleeper with a camera; NaN where none matched
    or the detection did not run). ``time_sigma_s`` is set when the camera centres
    were fused with the LDV-found passages (:func:`fused_with_passages`): the time
    uncertainty of each centre used, ``n_fused`` of which combine both.
    """

    source: str  # "camera", "encoder" or "ldv"
    centre_times_s: np.ndarray
    speeds_m_s: np.ndarray
    sync: ClockSync | None
    sync_warning: str | None
    passages: SleeperPassages | None
    agreement: PassageAgreement | None
    passage_message: str | None
    passage_confidence: np.ndarray
    detection_s: float
    time_sigma_s: np.ndarray | None = None  # of each centre, set when fused with the LDV's
    n_fused: int = 0  # camera centres combined with an LDV-found passage

    def summary(self) -> PassageSummary:
        p, a = self.passages, self.agreement
        return PassageSummary(
            source=self.source, detected=p is not None, message=self.passage_message,
            n_found=0 if p is None else p.n_sleepers,
            pattern_z=None if p is None else p.pattern_z,
            median_confidence=None if p is None else float(np.median(p.confidence)),
            used_signal_level=False if p is None else p.used_signal_level,
            feature_weights=None if p is None else p.feature_weights,
            camera_sleepers=None if a is None else a.n_reference,
            camera_found_fraction=None if a is None else a.found_fraction,
            camera_extra=None if a is None else a.n_extra,
            median_abs_time_difference_s=None if a is None else a.median_abs_time_error_s,
            p95_abs_time_difference_s=None if a is None else a.p95_abs_time_error_s,
            median_abs_speed_difference=None if a is None else a.median_abs_speed_error,
            p95_abs_speed_difference=None if a is None else a.p95_abs_speed_error,
            detection_s=self.detection_s)


def camera_sync(rec: Recording) -> tuple[ClockSync, str | None]:
    """The clock fit from the reference objects, and its warning (if any) as text."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SyncWarning)
        sync = synchronise(rec.camera_reference_times_s, rec.ldv_reference_times_s)
    message = next((str(w.message) for w in caught if issubclass(w.category, SyncWarning)),
                   None)
    return sync, message


def _detect(rec: Recording) -> tuple[SleeperPassages | None, str | None, float]:
    start = time.perf_counter()
    try:
        found = find_passages(rec.ldv_velocity, rec.track.sleeper_spacing_m,
                              rec.track.sleeper_width_m, signal_level=rec.signal_level)
    except InputSignalError as exc:
        return None, str(exc), time.perf_counter() - start
    return found, None, time.perf_counter() - start


def _matched_confidence(centres: np.ndarray, speeds: np.ndarray,
                        found: SleeperPassages) -> np.ndarray:
    """Confidence of the LDV passage within a quarter pitch of each centre (else NaN)."""
    nearest, close = _quarter_pitch_match(found.centre_times_s, centres)
    return np.where(close, found.confidence[nearest], np.nan)


def _quarter_pitch_match(found_s: np.ndarray, centres: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
    """The LDV passage nearest each centre, and whether it lies within a quarter pitch."""
    nearest, distance_s = _nearest(found_s, centres)
    return nearest, distance_s <= 0.25 * np.gradient(centres)


def _nearest(t: np.ndarray, wanted: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index in the increasing ``t`` nearest to each of ``wanted``, and the distance [s]."""
    right = np.searchsorted(t, wanted).clip(1, len(t) - 1)
    nearest = np.where(np.abs(t[right - 1] - wanted) <= np.abs(t[right] - wanted),
                       right - 1, right)
    return nearest, np.abs(t[nearest] - wanted)


def _camera_centres(rec: Recording) -> tuple[np.ndarray, ClockSync, str | None, bool]:
    """The camera's (or encoder's) sleeper centres on the LDV clock, the clock sync, its
    warning, and whether the recording is a lab (encoder) one."""
    lab = rec.camera_source == "encoder" and rec.encoder is not None
    sync, sync_warning = camera_sync(rec)
    centres = lab_centre_times(rec) if lab else sync.camera_to_ldv(rec.camera_sleeper_times_s)
    return centres, sync, sync_warning, lab


def sleeper_centres(rec: Recording, path: Path, options: ProcessOptions) -> SleeperCentres:
    """Centres and speeds of ``rec``'s sleepers by ``options.sleeper_source`` (module doc).

    Raises
    ------
    RecordingError
        ``sleeper_source = "camera"`` without a camera; camera-free detection finds
        no sleeper pattern; centres that do not increase or speeds <= 0.
    """
    source = options.sleeper_source
    if source == "auto":
        source = "camera" if rec.has_camera else "ldv"
    if source == "camera" and not rec.has_camera:
        raise RecordingError(f"{path}: process.sleeper_source = 'camera' but the recording "
                             "has no /camera group; use 'auto' or 'ldv' (camera-free)")
    spacing = rec.track.sleeper_spacing_m
    if source == "ldv":
        found, message, seconds = _detect(rec)
        if found is None:
            raise RecordingError(f"{path}: camera-free mode: {message}")
        return SleeperCentres("ldv", found.centre_times_s, found.speeds_m_s, None, None,
                              found, None, None, found.confidence, seconds)
    centres, sync, sync_warning, lab = _camera_centres(rec)
    if np.any(np.diff(centres) <= 0):
        raise RecordingError(f"{path}: sleeper centre times do not increase in the LDV clock")
    speeds = sleeper_speeds_m_s(centres, spacing)
    if not np.all(speeds > 0):
        raise RecordingError(f"{path}: non-positive speed estimate; check the sleeper times")
    found, message, seconds, agreement = None, None, 0.0, None
    confidence = np.full(len(centres), np.nan)
    if options.passage_check and not lab:
        found, message, seconds = _detect(rec)
        if found is not None:
            agreement = compare_passages(found.centre_times_s, found.speeds_m_s, centres,
                                         speeds)
            confidence = _matched_confidence(centres, speeds, found)
    fused = None
    if found is not None and options.weighting == "adaptive" and options.fuse_passages:
        fused = fused_with_passages(rec, sync, centres, found)
        centres, speeds = fused.centre_times_s, sleeper_speeds_m_s(fused.centre_times_s,
                                                                   spacing)
    return SleeperCentres("encoder" if lab else "camera", centres, speeds, sync, sync_warning,
                          found, agreement, message, confidence, seconds,
                          None if fused is None else fused.sigma_s,
                          0 if fused is None else int(np.count_nonzero(fused.fused)))


def fused_with_passages(rec: Recording, sync: ClockSync, centres: np.ndarray,
                        found: SleeperPassages) -> FusedCentres:
    """The camera centres combined with the LDV-found passages by inverse variance.

    Each camera centre (time sigma from the clock map and the camera jitter,
    :func:`~railldv.processing.uncertainty.camera_time_sigma_s`) is paired with the
    LDV passage within a quarter pitch of it, whose time sigma is the jitter the
    LDV-found sequence itself shows (the same fourth-difference estimate as the
    camera's, on the detector's centre times). A passage that disagrees with its
    neighbours in that sequence (:func:`~railldv.processing.uncertainty.sequence_outliers`:
    the detector slipped there) or with the camera beyond the gate is not used, nor
    is one whose neighbour's is not (the detector's errors come in runs). If the fused
    centres do not increase (two camera centres pulled onto one passage) the camera
    centres are kept.
    """
    _, camera_sigma = camera_time_sigma_s(rec, sync)
    ldv_sigma = camera_jitter_s(found.centre_times_s)
    nearest, close = _quarter_pitch_match(found.centre_times_s, centres)
    usable = close & ~sequence_outliers(found.centre_times_s, ldv_sigma)[nearest]
    ldv_times = np.where(usable, found.centre_times_s[nearest], np.nan)
    fused = fuse_centre_times(centres, camera_sigma, ldv_times, ldv_sigma,
                              with_neighbours=True)
    if np.any(np.diff(fused.centre_times_s) <= 0):
        return FusedCentres(centres, camera_sigma, np.zeros(len(centres), bool))
    return fused


def trackside_rows(rec: Recording, centres: SleeperCentres
                   ) -> tuple[dict[int, tuple[int, ...]], str | None]:
    """Result sleeper (row) -> trackside columns on it; and why columns are not compared.

    ``/trackside/sleeper_indices`` count the camera's sleepers. With the sleepers from the
    camera (or encoder) they are the rows. With the sleepers from the LDV signal and a
    camera in the recording, each column goes to the LDV-found sleeper within a quarter
    pitch of its camera sleeper's time (LDV clock); without a camera nothing ties the
    indices to the LDV-found sleepers, and the note says so.
    """
    if rec.trackside is None:
        return {}, None
    indices = np.asarray(rec.trackside.sleeper_indices, np.int64)
    if centres.source != "ldv":
        rows, n_rows = indices, rec.n_sleepers
    elif not rec.has_camera:
        return {}, (f"{indices.size} trackside accelerometer(s) not compared: "
                    "/trackside/sleeper_indices count the camera's sleepers and the recording "
                    "has no camera to tie them to the sleepers found in the LDV signal")
    else:
        camera = _camera_centres(rec)[0]
        inside = (indices >= 0) & (indices < camera.size)
        wanted = camera[indices.clip(0, camera.size - 1)]
        nearest, distance_s = _nearest(centres.centre_times_s, wanted)
        pitch_s = rec.track.sleeper_spacing_m / centres.speeds_m_s[nearest]
        close = distance_s <= 0.25 * pitch_s
        rows, n_rows = np.where(inside & close, nearest, -1), len(centres.centre_times_s)
    out: dict[int, list[int]] = {}
    for column, row in enumerate(rows):
        if 0 <= row < n_rows:
            out.setdefault(int(row), []).append(column)
    placed = sum(len(v) for v in out.values())
    note = (None if placed == indices.size or centres.source != "ldv" else
            f"{indices.size - placed} trackside accelerometer(s) not compared: their camera "
            "sleepers have no LDV-found sleeper within a quarter pitch")
    return {k: tuple(v) for k, v in out.items()}, note
