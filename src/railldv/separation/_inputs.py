"""Input handling of :func:`~railldv.separation.separate`, ``separate_batch`` and the baselines."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import cache, lru_cache
from typing import Any

import numpy as np
from numba import njit
from pydantic import ValidationError

from railldv.config import RailLdvConfig, SeparationParams
from railldv.errors import InputSignalError, InvalidParameterError, format_validation_error
from railldv.separation.filters import check_band
from railldv.units import check_positive


@cache
def _default_params() -> SeparationParams:
    # frozen, so one shared instance is safe; validating a new one costs about 10 us a call
    return SeparationParams()


def resolve_params(params: Any = None) -> SeparationParams:
    """SeparationParams from None (defaults), a SeparationParams, a RailLdvConfig or a dict."""
    if params is None:
        return _default_params()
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


@njit(cache=True)
def scan_segment(x):
    """(index of the first +-inf or -1, number of finite samples, largest finite |x| or 0)
    of a 1-D float64 array, in one pass."""
    first_inf = -1
    n_finite = 0
    largest = 0.0
    for i in range(x.shape[0]):
        v = x[i]
        if np.isfinite(v):
            n_finite += 1
            a = abs(v)
            if a > largest:
                largest = a
        elif first_inf < 0 and not np.isnan(v):
            first_inf = i
    return first_inf, n_finite, largest


def check_segment(x: np.ndarray, n_min: int, name: str) -> tuple[int, float]:
    """Raise unless ``x`` is a valid segment; (finite samples, largest finite |x|)."""
    n = x.shape[0]
    if n == 0:
        raise InputSignalError(f"{name} is empty")
    first, n_finite, largest = scan_segment(x)
    if first >= 0:
        raise InputSignalError(
            f"{name} has an infinite value at sample {first}; replace it by NaN to have it "
            "imputed as a dropout"
        )
    if n < n_min or n_finite < n_min:
        raise InputSignalError(
            f"{name} has {n} samples ({n_finite} finite); the separation needs at least "
            f"{n_min} finite samples with these ARIMA orders and spike share (lower "
            "ar_order/ma_order, or spike_percent, for shorter segments)"
        )
    return n_finite, largest


def _ndim(item: Any) -> int:
    """np.ndim, or -1 for a ragged nested list (not an array of any shape)."""
    try:
        return np.ndim(item)
    except (TypeError, ValueError):
        return -1


def one_segment(x: Any, hint: str) -> np.ndarray:
    """``x`` as one float64 segment; a batch (2-D array, list of arrays) raises, with ``hint``."""
    if isinstance(x, np.ndarray) and x.ndim == 1:  # the common case, without the ABC check
        return as_segment(x)
    if isinstance(x, Sequence) and not isinstance(x, str) and any(_ndim(i) != 0 for i in x):
        raise InputSignalError(f"x is a list of arrays, not one segment; {hint}")
    if isinstance(x, np.ndarray) and x.ndim == 2:
        raise InputSignalError(f"x has shape {x.shape}, not one 1-D segment; {hint}")
    return as_segment(x)


def batch_segments(segments: Any) -> list[np.ndarray]:
    """Float64 segments of a batch: the rows of a 2-D array, or a list of 1-D arrays."""
    use = ("; separate_batch takes a 2-D array (one segment per row) or a list of 1-D arrays "
           "(use separate for one segment)")
    if isinstance(segments, np.ndarray) or not isinstance(segments, Sequence):
        try:
            arr = np.asarray(segments)
        except (TypeError, ValueError) as exc:
            raise InputSignalError(f"segments is not an array of numbers: {exc}") from None
        if arr.ndim != 2:
            raise InputSignalError(f"segments has shape {arr.shape}{use}")
        if arr.shape[0] == 0:
            raise InputSignalError("segments is an empty batch (0 rows)")
        return [as_segment(row, f"segment {i}") for i, row in enumerate(arr)]
    if len(segments) == 0:
        raise InputSignalError("segments is an empty batch")
    if not all(_ndim(item) == 1 for item in segments):
        raise InputSignalError(f"segments is not a list of 1-D arrays{use}")
    return [as_segment(item, f"segment {i}") for i, item in enumerate(segments)]


@lru_cache(maxsize=256)
def _checked_band(p: SeparationParams, fs: float) -> None:
    # a frozen SeparationParams and a float: cached, as check_band costs a few us a call
    # (an error is raised again each time: lru_cache keeps no exceptions)
    check_band(p.f_low_hz, p.f_high_hz, fs)


def _checked_settings(fs_hz: float, params: Any, n_min_for: Callable[[SeparationParams], int]
                      ) -> tuple[SeparationParams, float, int]:
    p = resolve_params(params)
    fs = check_positive("fs_hz", fs_hz)
    _checked_band(p, fs)
    return p, fs, n_min_for(p)


def prepare_one(x: Any, fs_hz: float, params: Any,
                n_min_for: Callable[[SeparationParams], int], *,
                hint: str = "use separate_batch for several segments",
                ) -> tuple[np.ndarray, SeparationParams, float]:
    """Validate a one-segment call: (segment, params, fs_hz) or a railldv error."""
    x0, p, fs, _, _ = prepare_scanned(x, fs_hz, params, n_min_for, hint=hint)
    return x0, p, fs


def prepare_scanned(x: Any, fs_hz: float, params: Any,
                    n_min_for: Callable[[SeparationParams], int], *,
                    hint: str = "use separate_batch for several segments",
                    ) -> tuple[np.ndarray, SeparationParams, float, int, float]:
    """:func:`prepare_one` and the segment's finite samples and largest finite |x| (its
    scan, not repeated by the caller)."""
    p, fs, n_min = _checked_settings(fs_hz, params, n_min_for)
    x0 = one_segment(x, hint)
    n_finite, largest = check_segment(x0, n_min, "x")
    return x0, p, fs, n_finite, largest


def prepare_batch(segments: Any, fs_hz: float, params: Any,
                  n_min_for: Callable[[SeparationParams], int]
                  ) -> tuple[list[np.ndarray], SeparationParams, float, list[tuple[int, float]]]:
    """Validate a batch call: (segments, params, fs_hz, each segment's (finite samples,
    largest finite |x|)) or a railldv error."""
    p, fs, n_min = _checked_settings(fs_hz, params, n_min_for)
    out = batch_segments(segments)
    scans = [check_segment(seg, n_min, f"segment {i}") for i, seg in enumerate(out)]
    return out, p, fs, scans
