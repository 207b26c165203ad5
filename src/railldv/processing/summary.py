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
class ProcessingSummary:
    """How one recording was processed: mode, clocks, corrections, failures."""

    recording_id: str
    mode: str  # "field (camera)" or "laboratory (encoder)"
    n_sleepers: int
    ldv_fs_hz: float
    ldv_samples: int
    sync: SyncSummary
    body_correction: BodyCorrectionSummary
    trackside: TracksideSummary
    weighting: str
    n_offsets: int
    separation_failures: int
    failure_messages: tuple[str, ...]
    spectrum: SpectrumSummary
    camera_jitter_s: float = float("nan")  # detection noise estimated from the sleeper times

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (tuples as lists) for JSON."""
        return _lists(dataclasses.asdict(self))


def _lists(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _lists(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_lists(v) for v in value]
    return value
