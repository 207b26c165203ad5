"""Typed summaries of a processed recording (what ``processing.json`` and the report show)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from railldv.results.schema import QualityFlag


@dataclass(frozen=True)
class SyncSummary:
    """The clock fit LDV = offset + (1 + drift) camera, from the reference objects."""

    method: str
    offset_s: float
    drift: float
    max_abs_residual_s: float
    n_references: int
    exceeds_tolerance: bool
    warning: str | None


@dataclass(frozen=True)
class BodyCorrectionSummary:
    """Whether the LDV's own vibration was subtracted, and how."""

    used: bool
    setting: str  # "auto", "on" or "off"
    channel_present: bool
    highpass_hz: float | None
    sleepers_not_fully_covered: int


@dataclass(frozen=True)
class TracksideSummary:
    """The sleepers with a trackside accelerometer, the integration high-pass, and ``note``:
    why accelerometers of the recording are not compared (None: all are, or there are none)."""

    sleepers: tuple[int, ...]
    highpass_hz: float | None
    note: str | None = None


@dataclass(frozen=True)
class SpectrumSummary:
    """The x1 spectrum strip of every sleeper: 0 to ``f_max_hz`` in ``points`` points."""

    f_max_hz: float
    points: int


@dataclass(frozen=True)
class PassageSummary:
    """Where the sleeper centres came from, and the camera-free detection's outcome.

    ``source``: ``"camera"``, ``"encoder"`` or ``"ldv"`` (found in the LDV signal).
    The ``camera_*`` and ``*_difference`` fields compare the LDV-found passages with
    the camera's (a camera sleeper is found when an LDV passage lies within a
    quarter of its pitch); they are None without a camera or when the detection did
    not run or found no pattern (``message`` says why).
    """

    source: str
    detected: bool
    message: str | None
    n_found: int
    pattern_z: float | None
    median_confidence: float | None
    used_signal_level: bool
    feature_weights: tuple[float, float, float] | None  # jumps, vibration, signal level
    camera_sleepers: int | None
    camera_found_fraction: float | None
    camera_extra: int | None
    median_abs_time_difference_s: float | None
    p95_abs_time_difference_s: float | None
    median_abs_speed_difference: float | None  # |v_ldv / v_camera - 1|
    p95_abs_speed_difference: float | None
    detection_s: float

    def line(self) -> str:
        """One sentence for the report."""
        if self.source == "ldv":
            return (f"sleepers found in the LDV signal (camera-free): {self.n_found}, "
                    f"median confidence {self.median_confidence:.2f}, pattern "
                    f"{self.pattern_z:.1f} noise sigmas")
        if self.camera_found_fraction is None:
            return f"sleepers from the {self.source}" + (
                f"; camera-free check: {self.message}" if self.message else "")
        return (f"sleepers from the {self.source}; camera-free check found "
                f"{100 * self.camera_found_fraction:.1f} % of them ({self.camera_extra} extra), "
                f"median |time difference| {1e3 * self.median_abs_time_difference_s:.2f} ms, "
                f"median |speed difference| {100 * self.median_abs_speed_difference:.2f} %")


@dataclass(frozen=True)
class ProcessingSummary:
    """How one recording was processed: mode, clocks, corrections, failures."""

    recording_id: str
    mode: str  # "field (camera)", "field (camera-free)" or "laboratory (encoder)"
    n_sleepers: int
    ldv_fs_hz: float
    ldv_samples: int
    sync: SyncSummary | None  # None: camera-free, one clock
    body_correction: BodyCorrectionSummary
    trackside: TracksideSummary
    weighting: str
    n_offsets: int
    separation_failures: int
    failure_messages: tuple[str, ...]
    spectrum: SpectrumSummary
    camera_jitter_s: float = float("nan")  # detection noise estimated from the sleeper times
    passages: PassageSummary | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (tuples as lists) for JSON."""
        return _lists(dataclasses.asdict(self))


def _lists(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _lists(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_lists(v) for v in value]
    return value


#: Flags that keep a sleeper out of a recording's statistics (median SNR, box plots): no
#: result, or next to a reference object (Section 5.2 leaves those out).
LEFT_OUT_OF_STATISTICS = int(QualityFlag.NO_RESULT | QualityFlag.NEAR_REFERENCE)


def in_statistics(flags: Any) -> Any:
    """True for the sleepers a recording's statistics use (see :data:`LEFT_OUT_OF_STATISTICS`)."""
    import numpy as np

    return (np.asarray(flags, np.int64) & LEFT_OUT_OF_STATISTICS) == 0


@dataclass(frozen=True)
class Headline:
    """What the terminal line and the report's key box say about one processed recording."""

    n_sleepers: int
    n_with_result: int
    n_in_statistics: int  # with a result and away from reference objects
    speed_min_kmh: float
    speed_max_kmh: float
    median_snr_db: float  # over the sleepers in the statistics

    def text(self) -> str:
        left_out = self.n_sleepers - self.n_in_statistics
        counted = (f"all {self.n_sleepers} sleepers with a result, none near a reference "
                   "object" if left_out == 0 else
                   f"{self.n_sleepers} sleepers, {self.n_with_result} with a result; "
                   f"{self.n_in_statistics} in the statistics ({left_out} without a result "
                   "or within a spacing of a reference object left out)")
        return (f"{counted}; speed {self.speed_min_kmh:.1f}-{self.speed_max_kmh:.1f} km/h; "
                f"median estimated SNR of the {self.n_in_statistics} "
                f"{self.median_snr_db:.1f} dB")


def headline(sleepers: Any) -> Headline:
    """The :class:`Headline` of a results table (one computation for terminal and report)."""
    import numpy as np

    used = in_statistics(sleepers["flags"].to_numpy())
    snr = sleepers["snr_db"].to_numpy(float)
    median = float(np.median(snr[used & np.isfinite(snr)])) if np.any(used) else float("nan")
    return Headline(
        n_sleepers=len(sleepers), n_with_result=int(np.isfinite(snr).sum()),
        n_in_statistics=int(used.sum()), speed_min_kmh=float(sleepers["speed_kmh"].min()),
        speed_max_kmh=float(sleepers["speed_kmh"].max()), median_snr_db=median)
