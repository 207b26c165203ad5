"""Input handling shared by :func:`~railldv.separation.separate` and the baselines."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from pydantic import ValidationError

from railldv.config import RailLdvConfig, SeparationParams
from railldv.errors import InputSignalError, InvalidParameterError, format_validation_error


def resolve_params(params: Any = None) -> SeparationParams:
    """SeparationParams from None (defaults), a SeparationParams, a RailLdvConfig or a dict."""
    if params is None:
        return SeparationParams()
    if isinstance(params, SeparationParams):
        return params
    if isinstance(params, RailLdvConfig):
        return params.separation
    if isinstance(params, dict):
        try:
            return SeparationParams(**params)
        except ValidationError as exc:
            raise InvalidParameterError(format_validation_error(
                exc, "invalid separation parameters",
                see="the [separation] keys of 'railldv config show'")) from None
    raise InvalidParameterError(
        "params must be None, a SeparationParams, a RailLdvConfig or a dict, "
        f"got {type(params).__name__}"
    )


def as_segment(x: Any, name: str = "x") -> np.ndarray:
    """A contiguous float64 1-D copy of ``x``; InputSignalError if not a real 1-D array."""
    try:
        arr = np.asarray(x)
    except (TypeError, ValueError) as exc:
        raise InputSignalError(f"{name} is not an array of numbers: {exc}") from None
    if arr.dtype.kind not in "biuf":
        raise InputSignalError(
            f"{name} must hold real numbers, got dtype {arr.dtype} (complex or non-numeric)"
        )
    if arr.ndim != 1:
        raise InputSignalError(f"{name} must be 1-D, got shape {arr.shape}")
    return np.array(arr, dtype=np.float64, order="C")


def check_segment(x: np.ndarray, n_min: int, name: str) -> None:
    n = x.shape[0]
    if n == 0:
        raise InputSignalError(f"{name} is empty")
    if np.isinf(x).any():
        first = int(np.flatnonzero(np.isinf(x))[0])
        raise InputSignalError(
            f"{name} has an infinite value at sample {first}; replace it by NaN to have it "
            "imputed as a dropout"
        )
    n_finite = int(np.isfinite(x).sum())
    if n < n_min or n_finite < n_min:
        raise InputSignalError(
            f"{name} has {n} samples ({n_finite} finite); the separation needs at least "
            f"{n_min} finite samples with these ARIMA orders (lower ar_order/ma_order for "
            "shorter segments)"
        )


def split_segments(x: Any) -> tuple[list[np.ndarray], bool]:
    if isinstance(x, np.ndarray) or not isinstance(x, Sequence):
        try:
            arr = np.asarray(x)
        except (TypeError, ValueError) as exc:
            raise InputSignalError(f"x is not an array of numbers: {exc}") from None
        if arr.ndim == 1:
            return [as_segment(arr)], False
        if arr.ndim == 2:
            if arr.shape[0] == 0:
                raise InputSignalError("x is an empty batch (0 rows)")
            return [as_segment(row, f"segment {i}") for i, row in enumerate(arr)], True
        raise InputSignalError(
            f"x must be 1-D (one segment) or 2-D (one segment per row), got shape {arr.shape}"
        )
    if len(x) == 0:
        raise InputSignalError("x is empty")
    if all(np.ndim(item) == 0 for item in x):
        return [as_segment(x)], False
    if len(x) and all(np.ndim(item) == 1 for item in x):
        return [as_segment(item, f"segment {i}") for i, item in enumerate(x)], True
    raise InputSignalError("a batch must be a list of 1-D arrays (one segment each)")


def prepare(
    x: Any, fs_hz: float, params: Any, n_min_for: Callable[[SeparationParams], int]
) -> tuple[list[np.ndarray], bool, SeparationParams, float]:
    """Validate a call: (segments, is_batch, params, fs_hz) or a railldv error."""
    from railldv.separation.filters import check_band
    from railldv.units import check_positive

    p = resolve_params(params)
    fs = check_positive("fs_hz", fs_hz)
    check_band(p.f_low_hz, p.f_high_hz, fs)
    n_min = n_min_for(p)
    segments, batch = split_segments(x)
    for i, seg in enumerate(segments):
        check_segment(seg, n_min, f"segment {i}" if batch else "x")
    return segments, batch, p, fs
