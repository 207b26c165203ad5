"""A segment's RMS vibration, RMS noise and the vibration's standard error, in one pass.

:func:`segment_metrics` returns, to the bit, ``(nan_rms(vibration), nan_rms(noise),
vibration_mean_square_se(vibration))`` (:func:`railldv.metrics.nan_rms`,
:func:`railldv.processing.quality.vibration_mean_square_se`). The vibration's squares
are taken once for both of its numbers, and a signal without NaN or inf (a finite sum of
squares shows it) skips the finite-sample copy: numpy's mean is the pairwise sum over
the count, which is what ``np.add.reduce`` gives. A signal with NaN (the noise at
dropouts) or squares that overflow takes the plain path. Per segment these small array
calls cost about as much as the spectrum of x1.
"""

from __future__ import annotations

import math

import numpy as np

from railldv.metrics import nan_rms
from railldv.processing.quality import mean_square_se_of_squares, vibration_mean_square_se


def _plain(vib: np.ndarray, xi: np.ndarray) -> tuple[float, float, float]:
    return nan_rms(vib), nan_rms(xi), vibration_mean_square_se(vib)


def _rms(total: float, count: int) -> float:
    return float(np.sqrt(np.float64(total) / count))  # np.mean's sum / count, then sqrt


def segment_metrics(vibration: np.ndarray, noise: np.ndarray) -> tuple[float, float, float]:
    """(RMS of x2, NaN-aware RMS of xi, relative standard error of x2's mean square)."""
    vib, xi = np.asarray(vibration), np.asarray(noise)
    if vib.dtype != np.float64 or xi.dtype != np.float64 or vib.ndim != 1 or xi.ndim != 1:
        return _plain(vib, xi)
    with np.errstate(over="ignore", invalid="ignore"):  # those cases take the plain path
        squares, noise_squares = vib * vib, xi * xi
        vib_total = float(np.add.reduce(squares))
        noise_total = float(np.add.reduce(noise_squares))
    if not (vib.size and math.isfinite(vib_total)):
        return _plain(vib, xi)  # NaN, inf or an overflowing square: as before, warnings too
    noise_rms = (_rms(noise_total, xi.size) if xi.size and math.isfinite(noise_total)
                 else nan_rms(xi))
    return _rms(vib_total, vib.size), noise_rms, mean_square_se_of_squares(squares)
