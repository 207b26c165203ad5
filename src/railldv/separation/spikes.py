"""Step 1: Haar spike indicators and spike labels (Section 3.1, Eqs. 11-12).

One-level Haar DWT of the raw signal x0, reconstruction from the detail
coefficients cD_1 only, R_d = |IDWT_D[cD_1]|. For the Haar wavelet this is
closed-form: samples 2k and 2k+1 form a pair, cD_1[k] = (x0[2k] - x0[2k+1])/sqrt(2)
and both samples of the pair get R_d = |x0[2k] - x0[2k+1]| / 2. So labels come
in pairs.

Conventions (tested against PyWavelets):

- **Odd length**: PyWavelets' default ``mode="symmetric"`` pairs the last
  sample with its own mirror copy, so its detail coefficient is 0 and
  R_d[N-1] = 0. We follow it: the last sample of an odd-length signal is
  labelled only if fewer than the requested number of samples have R_d > 0.
- **Count**: round(spike_percent/100 * N) samples are labelled, rounding half
  up (``floor(x + 0.5)``), computed as ``spike_percent * N / 100``.
- **Ties**: the order is R_d descending, ties broken by sample index
  ascending (a stable sort). When the count is odd the last labelled pair is
  split and its earlier sample is labelled.
- **NaN** (dropouts): a NaN sample is always labelled (it ranks above every
  finite R_d), so it is imputed in Step 2. A finite sample whose pair partner
  is NaN has no detail coefficient; :func:`spike_indicator` returns NaN for
  it and :func:`label_spikes` ranks it as R_d = 0. If there are more NaN
  samples than the count, all NaN samples (and nothing else) are labelled.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from railldv.errors import InputSignalError, InvalidParameterError


def spike_count(n_samples: int, spike_percent: float) -> int:
    """Number of labelled samples, round-half-up of P% * N (Step 1)."""
    if not 0 <= spike_percent < 100:
        raise InvalidParameterError(
            f"spike_percent must be in [0, 100), got {spike_percent!r}"
        )
    return math.floor(spike_percent * n_samples / 100.0 + 0.5)


def _pair_indicator(x: np.ndarray) -> np.ndarray:
    """|x[2k] - x[2k+1]| / 2 per Haar pair (the last sample alone gives 0)."""
    n = x.shape[-1]
    half = n // 2
    pairs = np.abs(x[..., 0 : 2 * half : 2] - x[..., 1 : 2 * half : 2]) * 0.5
    if n % 2:
        pairs = np.concatenate([pairs, np.zeros((*x.shape[:-1], 1))], axis=-1)
    return pairs


def spike_indicator(x: np.ndarray) -> np.ndarray:
    """Spike indicator R_d = |IDWT_D[DWT_D(x0)]| of a 1-D signal (Eqs. 11-12).

    Equal to ``abs(pywt.idwt(None, pywt.dwt(x, "haar")[1], "haar"))[:N]``.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise InputSignalError(f"spike_indicator needs a 1-D signal, got shape {x.shape}")
    pairs = _pair_indicator(x)
    return np.repeat(pairs, 2)[: x.shape[0]]


def label_spikes(x: np.ndarray, spike_percent: float) -> np.ndarray:
    """Boolean mask of the samples labelled as large spikes (Step 1).

    Labels ``spike_count(N, spike_percent)`` samples with the largest R_d
    (ties by index); NaN samples always (see the module docstring).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise InputSignalError(f"label_spikes needs a 1-D signal, got shape {x.shape}")
    n = x.shape[0]
    k = spike_count(n, spike_percent)
    missing = np.isnan(x)
    n_missing = int(missing.sum())
    if n_missing >= k:
        return missing if n_missing else np.zeros(n, dtype=bool)
    # The first k samples of the order (R_d descending, index ascending) are
    # those above the k-th largest value plus the first ones equal to it.
    if not n_missing:
        return _label_complete(x, k)
    priority = spike_indicator(x)
    priority = np.where(missing, np.inf, np.nan_to_num(priority, nan=0.0))
    threshold = np.partition(priority, n - k)[n - k]
    mask = priority > threshold
    need = k - int(np.count_nonzero(mask))
    mask[np.flatnonzero(priority == threshold)[:need]] = True
    return mask


@njit(cache=True)
def _label_complete(x, k):
    """:func:`label_spikes` of a signal without NaN, 1 <= k <= N, in one kernel.

    Sample values of R_d are the pair values, each twice (the lone last sample of
    an odd length: 0, the smallest possible), so the k-th largest sample value is
    the ceil(k / 2)-th largest pair value; selecting among the N / 2 pairs halves
    the work of a selection over the samples.
    """
    n = x.shape[0]
    half = n // 2
    pairs = np.empty(half)
    for i in range(half):
        pairs[i] = abs(x[2 * i] - x[2 * i + 1]) * 0.5
    rank = (k + 1) // 2  # the k-th largest sample value is the rank-th largest pair value
    threshold = np.partition(pairs, half - rank)[half - rank] if rank <= half else 0.0
    mask = np.zeros(n, dtype=np.bool_)
    need = k
    for i in range(half):
        if pairs[i] > threshold:
            mask[2 * i] = mask[2 * i + 1] = True
            need -= 2
    for i in range(n):  # ties at the threshold, by index
        if need == 0:
            break
        value = pairs[i // 2] if i < 2 * half else 0.0
        if value == threshold and not mask[i]:
            mask[i] = True
            need -= 1
    return mask
