"""Baselines with the call shape of :func:`~railldv.separation.separate`.

Each takes ``(x, fs_hz, params=None)`` with one 1-D segment ``x``, as
:func:`~railldv.separation.separate` does, and returns one
:class:`~railldv.separation.Separation` (a 2-D array or a list of arrays
raises :class:`~railldv.errors.InputSignalError`: call it once per segment).
Each replaces Steps 1-2 by a simpler despiking of x0 into x1 and keeps Step 3
(the same zero-phase band-pass / high-pass with ``params``), so the
comparison isolates Steps 1-2:

- :func:`direct`: Step 3 only, x1 = x0 ("Direct" in Fig. 7 of the paper).
- :func:`median_filter`: x1 = running median of x0 (``kernel_size`` samples,
  edges by nearest-value extension).
- :func:`wavelet_denoise`: x1 = soft-thresholded wavelet reconstruction
  (PyWavelets ``wavedec``/``waverec``, ``wavelet``, ``level`` levels, the
  universal threshold sigma sqrt(2 ln N) with sigma = MAD(cD_1) / 0.6745).
- :func:`hampel_filter`: samples further than ``n_sigmas`` scaled MADs from
  the median of their ``2 half_window + 1`` window are replaced by that
  median (edges by reflection); ``labelled`` marks them.

NaN dropouts are filled by linear interpolation between the nearest finite
samples before the baseline runs (and ``labelled``); +-inf is rejected.
Minimum length: 2 samples.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy import ndimage

from railldv.config import SeparationParams
from railldv.errors import InvalidParameterError
from railldv.separation._inputs import prepare_one
from railldv.separation._selection import MAD_TO_SIGMA
from railldv.separation.filters import split_bands
from railldv.separation.method import Separation, make_result

MIN_LENGTH = 2


def _fill_nan(x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    missing = np.isnan(x0)
    if not missing.any():
        return x0, missing
    idx = np.arange(x0.shape[0])
    return np.interp(idx, idx[~missing], x0[~missing]), missing


def _run(x: Any, fs_hz: float, params: Any, despike) -> Separation:
    x0, p, fs = prepare_one(x, fs_hz, params, lambda _p: MIN_LENGTH,
                            hint="call the baseline once per segment")
    filled, missing = _fill_nan(x0)
    x1, labelled = despike(filled)
    x2, xi2 = split_bands(x1, fs, p.f_low_hz, p.f_high_hz, p.filter_order)
    return make_result(x0, x1, x2, xi2, labelled | missing, p, fs)


def direct(x: Any, fs_hz: float, params: SeparationParams | Any = None):
    """Step 3 alone on the raw signal."""
    return _run(x, fs_hz, params, lambda x0: (x0.copy(), np.zeros(x0.shape[0], dtype=bool)))


def median_filter(x: Any, fs_hz: float, params: SeparationParams | Any = None, *,
                  kernel_size: int = 9):
    """Running-median despiking, then Step 3."""
    if not (isinstance(kernel_size, int | np.integer) and kernel_size >= 1 and kernel_size % 2):
        raise InvalidParameterError(f"kernel_size must be an odd integer >= 1, got {kernel_size!r}")

    def despike(x0):
        return (ndimage.median_filter(x0, size=int(kernel_size), mode="nearest"),
                np.zeros(x0.shape[0], dtype=bool))

    return _run(x, fs_hz, params, despike)


def wavelet_denoise(x: Any, fs_hz: float, params: SeparationParams | Any = None, *,
                    wavelet: str = "db4", level: int | None = None):
    """Universal-threshold soft wavelet denoising (Donoho & Johnstone), then Step 3."""
    import pywt

    try:
        wav = pywt.Wavelet(wavelet)
    except ValueError:
        raise InvalidParameterError(f"unknown wavelet {wavelet!r}; see pywt.wavelist()") from None

    def despike(x0):
        n = x0.shape[0]
        max_level = pywt.dwt_max_level(n, wav.dec_len)
        lev = max_level if level is None else min(int(level), max_level)
        if lev < 1:
            return x0.copy(), np.zeros(n, dtype=bool)
        coeffs = pywt.wavedec(x0, wav, level=lev)
        sigma = float(np.median(np.abs(coeffs[-1]))) / 0.6745
        threshold = sigma * np.sqrt(2.0 * np.log(n))
        coeffs[1:] = [pywt.threshold(c, threshold, mode="soft") for c in coeffs[1:]]
        return pywt.waverec(coeffs, wav)[:n], np.zeros(n, dtype=bool)

    if level is not None and not (isinstance(level, int | np.integer) and level >= 1):
        raise InvalidParameterError(f"level must be an integer >= 1 or None, got {level!r}")
    return _run(x, fs_hz, params, despike)


def hampel_filter(x: Any, fs_hz: float, params: SeparationParams | Any = None, *,
                  half_window: int = 5, n_sigmas: float = 3.0):
    """Hampel identifier: replace outliers by the window median, then Step 3."""
    if not (isinstance(half_window, int | np.integer) and half_window >= 1):
        raise InvalidParameterError(f"half_window must be an integer >= 1, got {half_window!r}")
    if not n_sigmas > 0:
        raise InvalidParameterError(f"n_sigmas must be > 0, got {n_sigmas!r}")

    def despike(x0):
        k = int(half_window)
        padded = np.pad(x0, k, mode="reflect") if x0.shape[0] > k else np.pad(x0, k, "edge")
        windows = sliding_window_view(padded, 2 * k + 1)
        med = np.median(windows, axis=1)
        mad = MAD_TO_SIGMA * np.median(np.abs(windows - med[:, None]), axis=1)
        outlier = np.abs(x0 - med) > n_sigmas * mad
        return np.where(outlier, med, x0), outlier

    return _run(x, fs_hz, params, despike)


BASELINES = {
    "direct": direct,
    "median": median_filter,
    "wavelet": wavelet_denoise,
    "hampel": hampel_filter,
}
