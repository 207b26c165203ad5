"""Typed summaries of a processed recording (what ``processing.json`` and the report show)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any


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
    """The sleepers with a trackside accelerometer and the integration high-pass."""

    sleepers: tuple[int, ...]
    highpass_hz: float | None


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
