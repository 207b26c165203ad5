"""Separation metrics (Sections 3.2 and 5): RMS, RMS error, Pearson correlation, SNR (Eq. 13).

The one home of these measures in railldv; each meaning has one function.

Strict (scores of a separation against the truth): :func:`rms`, :func:`rms_error`,
:func:`pearson_correlation` and :func:`snr_db` take 1-D arrays of finite numbers and
raise :class:`railldv.errors.InputSignalError` on empty, non-finite, non-1-D or
mismatched input (mask dropouts out before calling). :func:`rms` is scaled by the peak,
so it neither overflows nor underflows.

NaN-aware (measurements with dropouts, per-segment tables): :func:`nan_rms` and
:func:`nan_pearson_correlation` use the finite samples only and return NaN where the
value is undefined; :func:`pooled_rms` is the RMS of several signals weighted equally;
:func:`snr_db_from_rms` is Eq. 13 element-wise on arrays of RMS values (NaN where
undefined). They use the textbook formulas, unscaled.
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


def snr_db_from_rms(rms_vibration: Any, rms_noise: Any) -> np.ndarray:
    """Eq. 13 on RMS values, element-wise: 20 log10(rms_vibration / rms_noise) [dB].

    NaN wherever either value is not > 0 (or NaN); arrays broadcast.
    """
    vib = np.asarray(rms_vibration, float)
    noise = np.asarray(rms_noise, float)
    ok = (vib > 0) & (noise > 0)
    ratio = np.divide(vib, noise, out=np.ones(np.broadcast(vib, noise).shape), where=ok)
    return np.where(ok, 20.0 * np.log10(ratio), np.nan)


def _floats(x: Any) -> np.ndarray:
    arr = np.asarray(x)
    return arr if arr.dtype.kind == "f" else arr.astype(float)


def nan_rms(x: Any) -> float:
    """sqrt(mean(x^2)) over the finite samples of ``x``; NaN if there is none.

    Float arrays keep their precision (float32 stays float32 until the result).
    """
    arr = _floats(x)
    finite = np.isfinite(arr)
    if not finite.any():
        return math.nan
    return float(np.sqrt(np.mean(np.square(arr[finite]))))


def pooled_rms(signals: Any) -> float:
    """RMS of several signals, each weighted equally: sqrt(mean_i(mean(x_i^2)))."""
    return math.sqrt(float(np.mean([np.mean(np.square(_floats(x))) for x in signals])))


def nan_pearson_correlation(a: Any, b: Any, *, min_samples: int = 3) -> float:
    """Pearson correlation over the samples finite in both ``a`` and ``b``.

    NaN with fewer than ``min_samples`` such samples or for a constant signal.
    """
    x, y = _floats(a), _floats(b)
    if x.shape != y.shape:
        raise InputSignalError(f"a and b must have one shape, got {x.shape} and {y.shape}")
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < min_samples:
        return math.nan
    x, y = x[ok] - x[ok].mean(), y[ok] - y[ok].mean()
    denom = math.sqrt(float(x @ x) * float(y @ y))
    return float(x @ y) / denom if denom > 0 else math.nan
