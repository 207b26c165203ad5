"""The vibration-noise separation of Section 3.1: Steps 1-3 on one segment or a batch.

>>> import numpy as np, railldv
>>> x = np.random.default_rng(0).standard_normal(7200) * 1e-3
>>> sep = railldv.separate(x, fs_hz=100e3)            # SeparationParams() defaults
>>> sep.vibration.shape, int(sep.labelled.sum())
((7200,), 1800)

Input rules (all raise :class:`railldv.errors.InputSignalError` otherwise):

- :func:`separate` takes one segment, a 1-D array, and returns one
  :class:`Separation`; :func:`separate_batch` takes a batch, a 2-D array (one
  segment per row) or a list of 1-D arrays of any lengths, and returns a list;
- at least :func:`minimum_length` samples, and as many finite ones;
- NaN marks a dropout: it is always labelled in Step 1 and imputed in Step 2;
  ``noise`` and ``large_spikes`` are NaN there (nothing was measured to
  split), ``imputed`` and ``vibration`` are finite;
- +-inf is rejected (replace it by NaN to have it imputed);
- a constant segment is valid: its vibration is the constant (f_L = 0) and
  its noise is zero.

The computation is scale invariant: each segment is divided by its largest
absolute value before processing and the results are scaled back, so any
finite input (no overflow at 1e300, no underflow at 1e-300) works; outputs beyond
the largest float (a filter's overshoot of a step between +-1.8e308) saturate there.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from railldv.config import SeparationParams
from railldv.separation import arima, robust
from railldv.separation._inputs import prepare_batch, prepare_one, resolve_params
from railldv.separation.filters import split_bands
from railldv.separation.spikes import label_spikes, spike_count


@dataclass(frozen=True, eq=False)
class Separation:
    """Result of :func:`separate` on one segment (all arrays of the segment's length).

    Attributes
    ----------
    raw : x0, the input.
    imputed : x1, x0 with the labelled samples replaced (Step 2).
    vibration : x2, the band-pass of x1 (Step 3): the structural vibration.
    large_spikes : xi1 = x0 - x1 (Step 2).
    small_spikes : xi2, the high-pass of x1 at f_H (Step 3).
    noise : xi = xi1 + xi2, the speckle noise.
    labelled : samples labelled as large spikes in Step 1 (the robust method: the
        samples whose x1 differs from x0, and every NaN).
    """

    raw: np.ndarray
    imputed: np.ndarray
    vibration: np.ndarray
    large_spikes: np.ndarray
    small_spikes: np.ndarray
    noise: np.ndarray
    labelled: np.ndarray
    params: SeparationParams
    fs_hz: float
    arima_forward: arima.ArimaModel | None = field(default=None, repr=False)
    arima_backward: arima.ArimaModel | None = field(default=None, repr=False)

    @property
    def residual(self) -> np.ndarray:
        """x0 - x2 - xi: the band below f_L (with f_L > 0) plus the filters' end effects."""
        return self.raw - self.vibration - self.noise

    def __len__(self) -> int:
        return self.raw.shape[0]

    def __repr__(self) -> str:
        p = self.params
        return (
            f"Separation(n={len(self)}, fs_hz={self.fs_hz:g}, method={p.method}, "
            f"labelled={int(self.labelled.sum())}, "
            f"P={p.spike_percent:g}%, ARIMA({p.ar_order},{p.diff_order},{p.ma_order}), "
            f"band=[{p.f_low_hz:g}, {p.f_high_hz:g}] Hz, backend={p.arima_backend})"
        )


def minimum_length(params: SeparationParams | None = None) -> int:
    """Shortest accepted segment for ``params`` (129 samples with the defaults).

    Besides the ARIMA fit's rows, Step 2 needs a run of d unlabelled samples to start
    its Kalman filters. Step 1 labels whole Haar pairs (at most ceil(k / 2) of the
    N // 2 pairs for k labels; ties go by index), so one pair left unlabelled is such a
    run for d <= 2: a short segment with a large share P % (3 samples at P = 50 %)
    would otherwise be accepted and then fail to impute.
    """
    p = resolve_params(params)
    n = max(2, arima.minimum_length(p.ar_order, p.diff_order, p.ma_order))
    if p.diff_order == 0:
        return n
    while n // 2 - (spike_count(n, p.spike_percent) + 1) // 2 < 1:
        n += 1
    return n


def _separate_one(x0: np.ndarray, fs_hz: float, p: SeparationParams) -> Separation:
    finite = np.isfinite(x0)
    scale = float(np.max(np.abs(x0[finite]))) if finite.any() else 0.0
    if not scale > 0:
        scale = 1.0
    xs = x0 / scale
    labelled = label_spikes(xs, p.spike_percent)
    impute = arima.impute_statsmodels if p.arima_backend == "statsmodels" else arima.impute_numba
    x1s, model_f, model_b = impute(xs, labelled, p.ar_order, p.diff_order, p.ma_order)
    if p.method == "robust":
        refined, kept = robust.refine(xs, x1s, fs_hz, p.f_high_hz, p.filter_order,
                                      p.robust_threshold, p.robust_iterations,
                                      p.robust_min_kurtosis)
        if kept is not None:  # the refinement ran: the samples it changed are the labels
            x1s, labelled = refined, ~(refined == xs)  # (NaN != anything: labelled)
    x2s, xi2s = split_bands(x1s, fs_hz, p.f_low_hz, p.f_high_hz, p.filter_order)
    imputed = np.where(labelled, _scaled_back(x1s, scale), x0)  # unlabelled: exactly x0
    return make_result(x0, imputed, _scaled_back(x2s, scale), _scaled_back(xi2s, scale),
                       labelled, p, fs_hz, _rescaled(model_f, scale), _rescaled(model_b, scale))


_LARGEST = np.finfo(np.float64).max


def _saturated(a: np.ndarray) -> np.ndarray:
    """``a`` with +-inf (an overflow) replaced by +-the largest float, in place."""
    return np.clip(a, -_LARGEST, _LARGEST, out=a)


def _scaled_back(a: np.ndarray, scale: float) -> np.ndarray:
    """``a * scale``, saturating at +-the largest float: the filters overshoot a step by a
    few per cent, which near +-DBL_MAX is not representable (exact everywhere else)."""
    with np.errstate(over="ignore"):
        return _saturated(a * scale)


def make_result(raw, imputed, vibration, small_spikes, labelled, params, fs_hz,
                arima_forward=None, arima_backward=None) -> Separation:
    """A read-only :class:`Separation` with xi1 = x0 - x1 and xi = xi1 + xi2 (saturating
    at +-the largest float, see :func:`_scaled_back`)."""
    with np.errstate(over="ignore"):
        large = _saturated(raw - imputed)
        noise = _saturated(large + small_spikes)
    raw = raw.copy()
    for arr in (raw, imputed, vibration, small_spikes, large, noise, labelled):
        arr.setflags(write=False)
    return Separation(raw, imputed, vibration, large, small_spikes, noise, labelled, params,
                      float(fs_hz), arima_forward, arima_backward)


def _rescaled(model: arima.ArimaModel, scale: float) -> arima.ArimaModel:
    return dataclasses.replace(model, scale=scale)


def separate(x: Any, fs_hz: float, params: Any = None) -> Separation:
    """Separate sleeper vibration and speckle noise in one segment (Steps 1-3, Section 3.1).

    Parameters
    ----------
    x
        One segment x0: a 1-D array (or a list of numbers). For several segments use
        :func:`separate_batch`.
    fs_hz
        Sampling rate [Hz].
    params
        :class:`~railldv.config.SeparationParams` (None: the defaults of
        Section 3.2), a :class:`~railldv.config.RailLdvConfig` (its
        ``separation`` section) or a dict of its fields.

    Raises
    ------
    InputSignalError
        Empty, too short, infinite or non-numeric input; a 2-D array or a list of
        arrays (the message points to :func:`separate_batch`).
    InvalidParameterError
        fs_hz not finite > 0, f_high_hz >= fs/2, invalid parameters.
    """
    x0, p, fs = prepare_one(x, fs_hz, params, minimum_length)
    return _separate_one(x0, fs, p)


def _with_method(params: Any, method: str) -> SeparationParams:
    return resolve_params(params).model_copy(update={"method": method})


def separate_paper(x: Any, fs_hz: float, params: Any = None) -> Separation:
    """:func:`separate` with ``method = "paper"``: Steps 1-3 of Section 3.1 exactly."""
    return separate(x, fs_hz, _with_method(params, "paper"))


def separate_robust(x: Any, fs_hz: float, params: Any = None) -> Separation:
    """:func:`separate` with ``method = "robust"``, the default (see
    :mod:`~railldv.separation.robust`)."""
    return separate(x, fs_hz, _with_method(params, "robust"))


def separate_batch(segments: Any, fs_hz: float, params: Any = None) -> list[Separation]:
    """:func:`separate` of each segment of a batch, in order: one :class:`Separation` each.

    ``segments`` is a 2-D array (one segment per row) or a list of 1-D arrays (lengths
    may differ); every segment is checked before any is separated. The results equal
    :func:`separate` on each segment, bit for bit.
    """
    checked, p, fs = prepare_batch(segments, fs_hz, params, minimum_length)
    return [_separate_one(seg, fs, p) for seg in checked]
