"""Separation metrics (Sections 3.2 and 5): RMS, RMS error, Pearson correlation, SNR (Eq. 13).

All take 1-D arrays of finite numbers and raise
:class:`railldv.errors.InputSignalError` on empty, non-finite, non-1-D or
mismatched input (mask dropouts out before calling).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from railldv.errors import InputSignalError


def _vector(x: Any, name: str) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputSignalError(f"{name} must be an array of real numbers") from None
    if arr.ndim != 1:
        raise InputSignalError(f"{name} must be 1-D, got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise InputSignalError(f"{name} is empty")
    if not np.isfinite(arr).all():
        raise InputSignalError(
            f"{name} has non-finite values; mask dropouts (NaN) out before computing metrics"
        )
    return arr


def _pair(a: Any, b: Any, names: tuple[str, str]) -> tuple[np.ndarray, np.ndarray]:
    x = _vector(a, names[0])
    y = _vector(b, names[1])
    if x.shape != y.shape:
        raise InputSignalError(
            f"{names[0]} and {names[1]} must have the same length, got {x.shape[0]} and "
            f"{y.shape[0]}"
        )
    return x, y


def rms(x: Any) -> float:
    """Root mean square, sqrt(mean(x^2))."""
    arr = _vector(x, "x")
    peak = float(np.max(np.abs(arr)))
    if peak == 0.0:
        return 0.0
    # Scaled, so 1e-200 or 1e200 neither underflows nor overflows.
    return peak * math.sqrt(float(np.mean((arr / peak) ** 2)))


def rms_error(estimate: Any, truth: Any) -> float:
    """RMS of (estimate - truth) (Section 3.2)."""
    x, y = _pair(estimate, truth, ("estimate", "truth"))
    return rms(x - y)


def pearson_correlation(a: Any, b: Any) -> float:
    """Pearson correlation coefficient of two equally long signals (Section 3.2).

    Raises InputSignalError if either is constant (the coefficient is undefined).
    """
    x, y = _pair(a, b, ("a", "b"))
    xc = x - x.mean()
    yc = y - y.mean()
    sx = rms(xc)
    sy = rms(yc)
    if sx == 0.0 or sy == 0.0:
        raise InputSignalError("pearson_correlation is undefined for a constant signal")
    value = float(np.mean((xc / sx) * (yc / sy)))
    return min(1.0, max(-1.0, value))


def snr_db(vibration: Any, noise: Any) -> float:
    """SNR = 20 log10(RMS(vibration) / RMS(noise)) in dB (Eq. 13).

    +inf for zero noise with non-zero vibration; InputSignalError if both are zero.
    """
    v = _vector(vibration, "vibration")
    n = _vector(noise, "noise")
    rv, rn = rms(v), rms(n)
    if rn == 0.0:
        if rv == 0.0:
            raise InputSignalError("snr_db is undefined: vibration and noise are both zero")
        return math.inf
    if rv == 0.0:
        return -math.inf
    return 20.0 * math.log10(rv / rn)
