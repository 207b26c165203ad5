"""Study settings (pydantic) and the speed-list syntax of the CLI."""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field, field_validator

from railldv.errors import InvalidParameterError
from railldv.units import MAX_SPEED_KMH

#: Most speeds one study runs (each is a full simulation and separation per seed).
MAX_STUDY_SPEEDS = 200

PAPER_SPIKE_PERCENTS = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 60.0)
PAPER_AR_ORDERS = (1, 2, 5, 10, 15, 20, 30, 40)
QUICK_SPEEDS_KMH = (2.0, 4.0, 10.0, 20.0)


class StudySettings(BaseModel):
    """What a speed study computes. Speeds in km/h at this interface."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    speeds_kmh: tuple[float, ...] = Field(
        tuple(float(v) for v in range(1, 21)), description="speeds [km/h]"
    )
    n_sleepers: int = Field(9, ge=1, description="middle sleepers analysed per run [-]")
    n_seeds: int = Field(1, ge=1, le=1000, description="track/noise realisations per speed [-]")
    seed: int = Field(0, ge=0, description="base seed of every random draw [-]")
    spike_percents: tuple[float, ...] = Field(
        PAPER_SPIKE_PERCENTS, description="P% sweep of Fig. 7a (ar_order fixed at 20) [%]"
    )
    ar_orders: tuple[int, ...] = Field(
        PAPER_AR_ORDERS, description="p_A sweep of Fig. 7b (spike_percent fixed at 25) [-]"
    )
    tuning_speeds_kmh: tuple[float, ...] | None = Field(
        None,
        description="speeds of the tuning sweeps; default: the study speeds; () for none [km/h]",
    )
    baselines: tuple[str, ...] = Field(
        ("direct", "median", "wavelet", "hampel"), description="baseline methods compared"
    )
    response_half_width_spacings: float = Field(
        1.5, gt=0, description="full-response window: wheel within this many d_s [-]"
    )
    cost_budget_factor: float = Field(
        2.0,
        gt=0,
        description="tuning budget: CPU time per segment at most this multiple of the "
        "paper's setting (P = 25 %, p_A = 20) [-]",
    )
    bootstrap_samples: int = Field(1000, ge=10, le=100_000, description="for the optimal speed")

    @field_validator("speeds_kmh", "tuning_speeds_kmh")
    @classmethod
    def _positive_speeds(cls, speeds: tuple[float, ...] | None, info) -> tuple[float, ...] | None:
        if speeds is None:
            return None
        if not speeds and info.field_name == "speeds_kmh":
            raise ValueError("the speed list is empty; give at least one speed in km/h")
        _check_speed_list(speeds)
        return tuple(sorted(set(speeds)))

    @property
    def resolved_tuning_speeds(self) -> tuple[float, ...]:
        return self.tuning_speeds_kmh if self.tuning_speeds_kmh is not None else self.speeds_kmh


def quick_settings(**overrides) -> StudySettings:
    """The ``--quick`` study: a few speeds, fewer sweep points, the same physics."""
    base = {
        "speeds_kmh": QUICK_SPEEDS_KMH,
        "spike_percents": (0.0, 10.0, 25.0, 40.0),
        "ar_orders": (2, 5, 20),
        "tuning_speeds_kmh": (2.0, 20.0),
        "bootstrap_samples": 300,
    }
    base.update(overrides)
    return StudySettings(**base)


def parse_speeds(text: str) -> tuple[float, ...]:
    """Parse ``"1:20:1"`` (start:stop:step, stop included) or ``"2,4,8"`` into km/h values."""
    text = text.strip()
    if not text:
        raise InvalidParameterError("the speed list is empty; use e.g. --speeds 2,4,8 or 1:20:1")
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) not in (2, 3):
                raise ValueError
            start, stop = parts[0], parts[1]
            step = parts[2] if len(parts) == 3 else 1.0
            if step <= 0 or stop < start:
                raise InvalidParameterError(
                    f"speed range {text!r} needs start <= stop and a step > 0"
                )
            count = math.floor((stop - start) / step + 1e-9) + 1
            if count > MAX_STUDY_SPEEDS:
                raise InvalidParameterError(
                    f"speed range {text!r} gives {count:.4g} speeds; a study runs at most "
                    f"{MAX_STUDY_SPEEDS}: use a larger step")
            speeds = tuple(round(start + k * step, 10) for k in range(count))
        else:
            speeds = tuple(float(p) for p in text.split(",") if p.strip())
    except InvalidParameterError:
        raise
    except ValueError:
        raise InvalidParameterError(
            f"cannot read speeds {text!r}; use start:stop:step (1:20:1) or a list (2,4,8)"
        ) from None
    if not speeds:
        raise InvalidParameterError("the speed list is empty; use e.g. --speeds 2,4,8")
    try:
        _check_speed_list(speeds)
    except ValueError as exc:
        raise InvalidParameterError(str(exc)) from None
    return speeds


def _check_speed_list(speeds: tuple[float, ...]) -> None:
    """At most :data:`MAX_STUDY_SPEEDS` speeds, each in (0, MAX_SPEED_KMH] km/h."""
    if len(speeds) > MAX_STUDY_SPEEDS:
        raise ValueError(f"{len(speeds)} speeds; a study runs at most {MAX_STUDY_SPEEDS}: "
                         "give fewer speeds")
    bad = [v for v in speeds if not (math.isfinite(v) and 0 < v <= MAX_SPEED_KMH)]
    if bad:
        raise ValueError(f"speeds must be finite, > 0 km/h and at most {MAX_SPEED_KMH:g} km/h, "
                         f"got {bad[:5]}")


def middle_sleepers(n_track_sleepers: int, count: int) -> list[int]:
    """The ``count`` sleepers in the middle of a track of ``n_track_sleepers`` (0-based)."""
    if count > n_track_sleepers:
        raise InvalidParameterError(
            f"asked for {count} sleepers but the track has only {n_track_sleepers}; "
            "use --sleepers with a smaller number"
        )
    first = (n_track_sleepers - count) // 2
    return list(range(first, first + count))
