"""Unit conversions and checks at the user interface (speeds are km/h there, SI inside)."""

from __future__ import annotations

import math

from railldv.errors import InvalidParameterError

KMH_PER_MS = 3.6


def kmh_to_ms(speed_kmh: float) -> float:
    """Convert km/h to m/s."""
    return float(speed_kmh) / KMH_PER_MS


def ms_to_kmh(speed_ms: float) -> float:
    """Convert m/s to km/h."""
    return float(speed_ms) * KMH_PER_MS


def check_speed_kmh(speed_kmh: float) -> float:
    """Return ``speed_kmh`` as float, or raise if it is not a finite speed > 0 km/h."""
    try:
        value = float(speed_kmh)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"speed_kmh must be a number, got {speed_kmh!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise InvalidParameterError(
            f"speed_kmh must be a finite speed above 0 km/h, got {speed_kmh!r}"
        )
    return value


def check_positive(name: str, value: float) -> float:
    """Return ``value`` as float, or raise naming ``name`` if it is not finite and > 0."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(out) or out <= 0:
        raise InvalidParameterError(f"{name} must be finite and > 0, got {value!r}")
    return out
