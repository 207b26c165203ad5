"""The default separation: the paper's Steps 1-2, then band-limited residual despiking.

Model: x0 = x + e with the vibration x band-limited to [0, f_H] and the noise e
heavy-tailed (a background plus spikes of any width). Starting from the paper's
Steps 1-2 (Haar labels of P % of the samples, ARIMA imputation, x1), the
refinement judges every sample against a band-limited fit s = LP_fH(x1):

    r = x0 - s,   sigma = 1.4826 MAD(r),   keep = |r| <= c sigma,
    x1 <- x0 where kept, s where not,   s <- LP_fH(x1),

repeated ``iterations`` times from s = LP_fH(running median of x1 over half a
period of f_H). It is iteratively reweighted least squares for a
band-limited fit under a hard-rejection (skipped-mean) noise law (Huber 1981 ch. 7;
Maronna, Martin & Yohai 2006 ch. 2), each step a Papoulis-Gerchberg update: the
rejected samples take the band-limited fit, the kept ones are the measurement
exactly. The paper's share P % is fixed; here the share adapts: spikes wider than a
Haar pair, which Step 1 misses at low speed, are rejected, and samples Step 1
labelled although they fit are given back.

Gate. The refinement only runs when the first residual is heavy-tailed, excess
kurtosis above ``min_kurtosis`` (a Gaussian residual has 0): on dense, near-Gaussian
noise (high speed, Appendix B) rejecting its tails loses more vibration than noise
(measured, docs/separation.md), and the paper's Step 2 result is kept.

NaN samples (dropouts) are never kept: they take the band-limited fit.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from railldv.separation.filters import zero_phase

_MAD_TO_SIGMA = 1.4826
#: Residuals below this (the segment is scaled to max |x0| = 1) are round-off: nothing to
#: refine (a constant segment's low-pass differs from it by a few ulp).
_ROUNDOFF = 1e-12


def excess_kurtosis(r: np.ndarray) -> float:
    """Sample excess kurtosis m4 / m2^2 - 3 of ``r`` (0 for a Gaussian; NaN if constant)."""
    c = r - r.mean()
    m2 = float(np.mean(c * c))
    return float(np.mean(c**4)) / (m2 * m2) - 3.0 if m2 > 0 else float("nan")


def median_window(fs_hz: float, f_high_hz: float) -> int:
    """Odd running-median length spanning half a period of f_H (25 samples: 2 kHz, 100 kHz)."""
    return 2 * max(1, round(fs_hz / (4.0 * f_high_hz))) + 1


def refine(x0: np.ndarray, x1: np.ndarray, fs_hz: float, f_high_hz: float, order: int,
           threshold: float, iterations: int, min_kurtosis: float
           ) -> tuple[np.ndarray, np.ndarray | None]:
    """The refinement of the module docstring from the imputed x1: (refined x1, kept).

    ``x0`` may hold NaN (never kept); ``x1`` is finite. ``x1`` is returned unchanged
    (``kept``: None) with ``iterations = 0``, a residual of round-off size, one not
    heavier-tailed than ``min_kurtosis`` or a residual scale of 0 (more than half the
    residuals exactly 0, e.g. a constant segment).
    """
    finite = ~np.isnan(x0)
    s = zero_phase(x1, f_high_hz, fs_hz, order, "lowpass")
    r = np.where(finite, x0 - s, 0.0)
    if (iterations < 1 or not np.max(np.abs(r)) > _ROUNDOFF
            or not excess_kurtosis(r[finite]) > min_kurtosis):
        return x1, None
    # Start from a fit no spike narrower than half a period of f_H can pull: the low-pass
    # of the running median of x1 (the rejection is not convex; the paper's x1 itself
    # still holds the wide spikes Step 1 missed).
    s = zero_phase(ndimage.median_filter(x1, size=median_window(fs_hz, f_high_hz),
                                         mode="nearest"), f_high_hz, fs_hz, order, "lowpass")
    r = np.where(finite, x0 - s, 0.0)
    kept = None
    current = x1
    for _ in range(iterations):
        sigma = _MAD_TO_SIGMA * float(np.median(np.abs(r[finite])))
        if not sigma > 0:
            break
        kept = finite & (np.abs(r) <= threshold * sigma)
        current = np.where(kept, x0, s)
        s = zero_phase(current, f_high_hz, fs_hz, order, "lowpass")
        r = np.where(finite, x0 - s, 0.0)
    return current, kept
