"""Unit conversions and checks at the user interface (speeds are km/h there, SI inside)."""

from __future__ import annotations

import math

from railldv.errors import InvalidParameterError

KMH_PER_MS = 3.6
#: Largest accepted speed (no rail vehicle is faster; absurd speeds would make the
#: simulators' grids explode in size).
MAX_SPEED_KMH = 1000.0


def kmh_to_ms(speed_kmh: float) -> float:
    """Convert km/h to m/s."""
    return float(speed_kmh) / KMH_PER_MS


def ms_to_kmh(speed_ms: float) -> float:
    """Convert m/s to km/h."""
    return float(speed_ms) * KMH_PER_MS


def check_speed_kmh(speed_kmh: float) -> float:
    """Return ``speed_kmh`` as float, or raise unless 0 < speed <= MAX_SPEED_KMH km/h."""
    if isinstance(speed_kmh, bool):
        raise InvalidParameterError(f"speed_kmh must be a number, got {speed_kmh!r}")
    try:
        value = float(speed_kmh)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"speed_kmh must be a number, got {speed_kmh!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise InvalidParameterError(
            f"speed_kmh must be a finite speed above 0 km/h, got {speed_kmh!r}"
        )
    if value > MAX_SPEED_KMH:
        raise InvalidParameterError(
            f"speed_kmh {speed_kmh!r} is above {MAX_SPEED_KMH:g} km/h; give the speed in km/h"
        )
    return value


def check_positive(name: str, value: float) -> float:
    """Return ``value`` as float, or raise naming ``name`` if it is not finite and > 0."""
    if isinstance(value, bool):
        raise InvalidParameterError(f"{name} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(out) or out <= 0:
        raise InvalidParameterError(f"{name} must be finite and > 0, got {value!r}")
    return out
