"""Per-sleeper LDV segments and their Gaussian weights (Sections 4 and 5.3, Fig. 12).

Section 4 cuts the LDV signal into one segment per sleeper: the time the laser
spot is on the sleeper (Eq. 6), ``d / v`` at the local speed ``v``, centred at
the estimated centre time. Section 5.3 guards against synchronisation error by
cutting overlapping segments at several offsets from the estimated centre and
averaging their results with Gaussian weights that fall towards zero as the
offset reaches the neighbouring sleepers.

Here the offsets are positions along the track, ``k * d_s / (h + 1)`` for
``k = -h..h`` (``n_offsets = 2h + 1``, all strictly between the neighbouring
sleeper centres), converted to time with the local speed. The paper's
Gaussian width is set so the weight function at a neighbouring sleeper centre
(offset +-d_s) is ``neighbour_ratio`` (default 1 %) of its peak:
``sigma = d_s / sqrt(2 ln(1 / neighbour_ratio))``. A width per sleeper may be
given instead (``weight_sigma_m``, the adaptive weighting of
:mod:`railldv.processing.uncertainty`); segments whose weight function is below
``min_relative_weight`` of its peak are then not cut at all. Weights are
normalised to sum to 1 over the segments that lie inside the record. A margin per
sleeper (``window_margin_m``, the adaptive weighting's measured uncertainty) shortens
every segment at both ends, so that its samples stay on the sleeper although the
centre is not known exactly.

Everything is a pure function on arrays: the processing pipeline reads each
sleeper's samples (:func:`iter_sleeper_segments`), runs the separation on each
segment, and combines the per-segment metrics with :func:`combine_segment_results`.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from railldv.errors import InputSignalError, InvalidParameterError
from railldv.metrics import snr_db_from_rms
from railldv.recording import Channel
from railldv.units import check_positive

#: Segments shorter than this many samples are not used (too short to separate).
DEFAULT_MIN_SAMPLES = 64


def segment_offsets_m(sleeper_spacing_m: float, n_offsets: int = 9) -> np.ndarray:
    """Offsets from the sleeper centre, strictly between the neighbouring centres [m]."""
    spacing = check_positive("sleeper_spacing_m", sleeper_spacing_m)
    if not (isinstance(n_offsets, int) and n_offsets >= 1 and n_offsets % 2 == 1):
        raise InvalidParameterError(f"n_offsets must be an odd integer >= 1, got {n_offsets!r}")
    half = n_offsets // 2
    return np.arange(-half, half + 1) * spacing / (half + 1)


def gaussian_sigma_m(sleeper_spacing_m: float, neighbour_ratio: float = 0.01) -> float:
    """sigma such that the Gaussian at +-d_s is ``neighbour_ratio`` of its peak [m]."""
    spacing = check_positive("sleeper_spacing_m", sleeper_spacing_m)
    if not 0 < neighbour_ratio < 1:
        raise InvalidParameterError(
            f"neighbour_ratio must lie in (0, 1), got {neighbour_ratio!r}"
        )
    return spacing / math.sqrt(2.0 * math.log(1.0 / neighbour_ratio))


def gaussian_weight_function(offsets_m: np.ndarray, sleeper_spacing_m: float,
                             neighbour_ratio: float = 0.01) -> np.ndarray:
    """Unnormalised Gaussian weight at ``offsets_m`` (1 at the centre)."""
    sigma = gaussian_sigma_m(sleeper_spacing_m, neighbour_ratio)
    return np.exp(-0.5 * (np.asarray(offsets_m, float) / sigma) ** 2)


def gaussian_shape(offsets_m: np.ndarray, sigma_m: np.ndarray) -> np.ndarray:
    """``exp(-o^2 / (2 sigma^2))`` for offsets (n_offsets,) and widths (n,), (n, n_offsets).

    A width of 0 puts the whole weight on the zero offset (the centre segment).
    """
    o = np.asarray(offsets_m, float)[None, :]
    sigma = np.asarray(sigma_m, float)[:, None]
    z = np.divide(o, sigma, out=np.where(o == 0, 0.0, np.inf) * np.ones_like(sigma),
                  where=sigma > 0)
    return np.exp(-0.5 * z * z)


def gaussian_weights(offsets_m: np.ndarray, sleeper_spacing_m: float,
                     neighbour_ratio: float = 0.01) -> np.ndarray:
    """Gaussian weights over ``offsets_m`` that sum to 1 (Fig. 12)."""
    w = gaussian_weight_function(offsets_m, sleeper_spacing_m, neighbour_ratio)
    return w / w.sum()


@dataclass(frozen=True)
class SegmentPlan:
    """Sample ranges and weights of every sleeper's segments.

    Arrays are (n_sleepers, n_offsets) unless noted. ``weights`` are 0 for the
    segments that are not ``valid`` (outside the record, or too short) and sum
    to 1 along each row that has any valid segment.
    """

    centre_times_s: np.ndarray  # (n_sleepers,), LDV clock
    speeds_m_s: np.ndarray  # (n_sleepers,)
    offsets_m: np.ndarray  # (n_offsets,)
    start: np.ndarray
    stop: np.ndarray
    valid: np.ndarray
    weights: np.ndarray
    segment_duration_s: np.ndarray  # (n_sleepers,), (d - 2 margin) / v
    short: np.ndarray  # (n_sleepers,) segments below min_samples
    fs_hz: float
    weight_sigma_m: np.ndarray  # (n_sleepers,) width of the Gaussian weights (0: centre)
    wanted: np.ndarray  # segments with weight enough to be cut (inside the record or not)

    @property
    def n_sleepers(self) -> int:
        return len(self.centre_times_s)

    @property
    def n_valid(self) -> np.ndarray:
        """Usable segments per sleeper."""
        return self.valid.sum(axis=1)

    @property
    def truncated(self) -> np.ndarray:
        """Sleepers with some, but not all, wanted segments outside the record."""
        return (self.n_valid < self.wanted.sum(axis=1)) & ~self.short

    def rows(self, sleepers: slice) -> SegmentPlan:
        """The plan of the sleepers ``sleepers`` (a slice; views, not copies)."""
        return dataclasses.replace(
            self, centre_times_s=self.centre_times_s[sleepers],
            speeds_m_s=self.speeds_m_s[sleepers], start=self.start[sleepers],
            stop=self.stop[sleepers], valid=self.valid[sleepers],
            weights=self.weights[sleepers],
            segment_duration_s=self.segment_duration_s[sleepers], short=self.short[sleepers],
            weight_sigma_m=self.weight_sigma_m[sleepers], wanted=self.wanted[sleepers])

    def span(self, sleeper: int) -> tuple[int, int]:
        """Sample range covering every valid segment of ``sleeper`` ((0, 0) if none)."""
        ok = self.valid[sleeper]
        if not ok.any():
            return 0, 0
        return int(self.start[sleeper, ok].min()), int(self.stop[sleeper, ok].max())


def plan_segments(centre_times_s: np.ndarray, speeds_m_s: np.ndarray, *, fs_hz: float,
                  n_samples: int, sleeper_width_m: float, sleeper_spacing_m: float,
                  t0_s: float = 0.0, n_offsets: int = 9, neighbour_ratio: float = 0.01,
                  min_samples: int = DEFAULT_MIN_SAMPLES,
                  weight_sigma_m: np.ndarray | float | None = None,
                  min_relative_weight: float = 0.0,
                  window_margin_m: np.ndarray | float | None = None) -> SegmentPlan:
    """Overlapping segments at offsets around each sleeper centre, with Gaussian weights.

    Parameters
    ----------
    centre_times_s
        Estimated sleeper-centre times in the LDV clock [s] (``ClockSync.camera_to_ldv``).
    speeds_m_s
        Local speed at each sleeper [m/s] (:func:`railldv.processing.speed.sleeper_speeds_m_s`).
    fs_hz, n_samples, t0_s
        The LDV channel: sample ``j`` is at ``t0_s + j / fs_hz``.
    sleeper_width_m, sleeper_spacing_m
        d and d_s [m]; the segment lasts ``d / v`` and the offsets reach towards +-d_s.
    n_offsets
        Odd number of segments per sleeper; 1 gives the centre-only cut of Section 4.
    neighbour_ratio
        Weight function at the neighbouring sleeper centres relative to its peak (the
        paper's fixed width; used when ``weight_sigma_m`` is None).
    min_samples
        Segments with fewer samples are not used.
    weight_sigma_m
        Width of the Gaussian weights per sleeper (or one for all) [m]; 0 puts all the
        weight on the centre segment.
    min_relative_weight
        Segments whose weight function is below this fraction of its peak are not cut.
    window_margin_m
        Per sleeper (or one for all) [m]: each segment is shortened by this much at both
        ends, to ``(d - 2 margin) / v``, so that it stays on the sleeper when the centre is
        off by up to the margin; at most ``d / 4`` (the window keeps half the sleeper).
        None or 0: the whole crossing, ``d / v`` (Eq. 6).
    """
    centres = np.asarray(centre_times_s, float)
    speeds = np.asarray(speeds_m_s, float)
    if centres.ndim != 1 or speeds.shape != centres.shape:
        raise InputSignalError(
            f"centre_times_s {centres.shape} and speeds_m_s {speeds.shape} must be equal 1-D"
        )
    if not (np.all(np.isfinite(centres)) and np.all(np.isfinite(speeds)) and np.all(speeds > 0)):
        raise InputSignalError("centre times must be finite and speeds finite and > 0")
    fs = check_positive("fs_hz", fs_hz)
    width = check_positive("sleeper_width_m", sleeper_width_m)
    offsets = segment_offsets_m(sleeper_spacing_m, n_offsets)
    duration = (width - 2.0 * _margins_m(window_margin_m, centres.shape, width)) / speeds
    length = np.maximum(np.rint(duration * fs).astype(np.int64), 1)
    mid = centres[:, None] + offsets[None, :] / speeds[:, None]
    # The window holds the sample instants with the spot on the sleeper (Eq. 6): their
    # centroid, start + (length - 1) / 2, is the nearest to mid (an interval [j, j + 1) / fs
    # per sample would place it half a sample early).
    start = np.rint((mid - t0_s) * fs - (length[:, None] - 1) / 2.0).astype(np.int64)
    stop = start + length[:, None]
    short = length < min_samples
    if weight_sigma_m is None:
        sigma = np.full(centres.shape, gaussian_sigma_m(sleeper_spacing_m, neighbour_ratio))
    else:
        sigma = np.broadcast_to(np.asarray(weight_sigma_m, float), centres.shape).copy()
        if not np.all(np.isfinite(sigma) & (sigma >= 0)):
            raise InputSignalError("weight_sigma_m must be finite and >= 0")
    if n_offsets == 1:
        sigma[:] = 0.0  # one segment: the width plays no part
    shape = gaussian_shape(offsets, sigma)
    wanted = shape >= min_relative_weight
    valid = wanted & (start >= 0) & (stop <= int(n_samples)) & ~short[:, None]
    raw = np.where(valid, shape, 0.0)
    total = raw.sum(axis=1, keepdims=True)
    weights = np.divide(raw, total, out=np.zeros_like(raw), where=total > 0)
    return SegmentPlan(centres, speeds, offsets, start, stop, valid, weights, duration,
                       short, fs, sigma, wanted)


def _margins_m(window_margin_m: np.ndarray | float | None, shape: tuple[int, ...],
               width_m: float) -> np.ndarray:
    """The window margins, validated and capped at a quarter of the sleeper width."""
    if window_margin_m is None:
        return np.zeros(shape)
    margin = np.broadcast_to(np.asarray(window_margin_m, float), shape)
    if not np.all(np.isfinite(margin) & (margin >= 0)):
        raise InputSignalError("window_margin_m must be finite and >= 0")
    return np.minimum(margin, width_m / 4.0)


def plan_centre_segments(centre_times_s: np.ndarray, speeds_m_s: np.ndarray, *,
                         fs_hz: float, n_samples: int, sleeper_width_m: float,
                         sleeper_spacing_m: float, t0_s: float = 0.0,
                         min_samples: int = DEFAULT_MIN_SAMPLES) -> SegmentPlan:
    """The centre-only cut of Section 4: one segment of ``d / v`` per sleeper, weight 1."""
    return plan_segments(centre_times_s, speeds_m_s, fs_hz=fs_hz, n_samples=n_samples,
                         sleeper_width_m=sleeper_width_m, sleeper_spacing_m=sleeper_spacing_m,
                         t0_s=t0_s, n_offsets=1, min_samples=min_samples)


def iter_sleeper_segments(channel: Channel, plan: SegmentPlan,
                          sleeper: int) -> Iterator[tuple[int, float, np.ndarray]]:
    """Yield ``(offset_index, weight, samples)`` for each valid segment of one sleeper.

    The samples covering all the sleeper's segments are read once from
    ``channel`` (which may be a lazy on-disk view), then sliced.
    """
    lo, hi = plan.span(sleeper)
    if hi <= lo:
        return
    block = channel.read(lo, hi)
    for k in np.flatnonzero(plan.valid[sleeper]):
        a, b = plan.start[sleeper, k] - lo, plan.stop[sleeper, k] - lo
        yield int(k), float(plan.weights[sleeper, k]), block[a:b]


def combine_weighted(weights: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Weighted average of per-segment ``values`` along the last axis, ignoring NaN.

    A segment whose value is NaN (e.g. its separation failed) is dropped and the
    remaining weights are renormalised; a row with no usable segment gives NaN.
    """
    w = np.asarray(weights, float)
    v = np.asarray(values, float)
    if w.shape != v.shape:
        raise InputSignalError(f"weights {w.shape} and values {v.shape} must have one shape")
    usable = np.isfinite(v) & (w > 0)
    w_used = np.where(usable, w, 0.0)
    total = w_used.sum(axis=-1)
    num = np.where(usable, w_used * np.where(usable, v, 0.0), 0.0).sum(axis=-1)
    return np.divide(num, total, out=np.full(total.shape, np.nan), where=total > 0)


def snr_db(rms_vibration: np.ndarray, rms_noise: np.ndarray) -> np.ndarray:
    """Deprecated alias of :func:`railldv.metrics.snr_db_from_rms` (goes in railldv 0.3)."""
    warnings.warn("railldv.processing.segmentation.snr_db is deprecated; use "
                  "railldv.metrics.snr_db_from_rms (snr_db_from_rms(rms_vibration, rms_noise))",
                  DeprecationWarning, stacklevel=2)
    return snr_db_from_rms(rms_vibration, rms_noise)


@dataclass(frozen=True)
class SleeperMetrics:
    """Per-sleeper results combined over segments (arrays of n_sleepers)."""

    rms_vibration: np.ndarray
    rms_noise: np.ndarray
    snr_db: np.ndarray
    n_segments: np.ndarray


def combine_segment_results(weights: np.ndarray, rms_vibration: np.ndarray,
                            rms_noise: np.ndarray,
                            segment_snr_db: np.ndarray | None = None) -> SleeperMetrics:
    """Weighted averages of per-segment RMS vibration, RMS noise and SNR (Section 5.3).

    All arrays are (n_sleepers, n_offsets). As in the paper each result is
    averaged with the weights, the SNR included (in dB); ``segment_snr_db``
    defaults to Eq. 13 on the per-segment RMS values.
    """
    seg_snr = (snr_db_from_rms(rms_vibration, rms_noise) if segment_snr_db is None
               else segment_snr_db)
    w = np.asarray(weights, float)
    used = np.isfinite(np.asarray(rms_vibration, float)) & np.isfinite(
        np.asarray(rms_noise, float)) & (w > 0)
    return SleeperMetrics(
        rms_vibration=combine_weighted(w, rms_vibration),
        rms_noise=combine_weighted(w, rms_noise),
        snr_db=combine_weighted(w, seg_snr),
        n_segments=used.sum(axis=-1),
    )
