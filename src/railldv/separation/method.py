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

from dataclasses import dataclass, field, fields
from functools import lru_cache
from typing import Any

import numpy as np

from railldv.config import SeparationParams
from railldv.errors import InputSignalError
from railldv.separation import _fused, arima, robust, wiener
from railldv.separation._inputs import prepare_batch, prepare_scanned, resolve_params
from railldv.separation.filters import step3_kernel, step3_settings
from railldv.separation.spectral import bins, subtract_noise_floor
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
    return _minimum_length(resolve_params(params))


@lru_cache(maxsize=64)
def _minimum_length(p: SeparationParams) -> int:
    n = max(2, arima.minimum_length(p.ar_order, p.diff_order, p.ma_order))
    if p.diff_order == 0:
        return n
    while n // 2 - (spike_count(n, p.spike_percent) + 1) // 2 < 1:
        n += 1
    return n


def _separate_one(x0: np.ndarray, fs_hz: float, p: SeparationParams, n_finite: int,
                  scale: float) -> Separation:
    """``x0`` checked, with its number of finite samples and largest finite |x0|."""
    if not scale > 0:
        scale = 1.0
    n = x0.shape[0]
    if p.arima_backend == "numba" and n_finite == n:
        n_labels = spike_count(n, p.spike_percent)
        if n_labels >= 1:
            return _separate_fused(x0, fs_hz, p, scale, n_labels)
    return _separate_stepwise(x0, fs_hz, p, scale)


def _separate_fused(x0: np.ndarray, fs_hz: float, p: SeparationParams, scale: float,
                    n_labels: int) -> Separation:
    """:func:`_separate_stepwise` in one numba call (no NaN, the numba backend, P > 0)."""
    parts, labelled, coefs, forward, backward, n_lost = _fused.separate_kernel(
        x0, scale, n_labels, *_fused.kernel_settings(p, fs_hz, x0.shape[0]))
    if n_lost:
        raise InputSignalError(arima.NO_RUN_MESSAGE)
    for arr in (x0, parts, labelled, coefs):  # parts' rows are views: read-only with it
        arr.setflags(write=False)
    ar, ma, d = p.ar_order, p.ma_order, p.diff_order
    models = [_frozen_instance(arima.ArimaModel, (
        coefs[lo : lo + ar], coefs[lo + ar : lo + ar + ma], d, sigma2, mean, status, scale))
        for lo, (sigma2, mean, status) in ((0, forward), (ar + ma, backward))]
    return _frozen_instance(Separation, (x0, parts[0], parts[1], parts[3], parts[2], parts[4],
                                         labelled, p, float(fs_hz), *models))


def _shrunk(x1s: np.ndarray, xs: np.ndarray, fs_hz: float, p: SeparationParams, ran: bool,
            window: int, long_median: np.ndarray, step3: tuple
            ) -> tuple[np.ndarray, bool, np.ndarray]:
    """(x1 after the robust method's last stages, whether they apply, its low-pass where
    the Wiener filter computed it or an empty array): the optional
    noise-floor subtraction (:mod:`~railldv.separation.spectral`) where the refinement ran
    and the Wiener filter (:mod:`~railldv.separation.wiener`) where the vote's running
    median grew past its first length (``window``, 0 where the despiking did not run), so
    that ``robust_iterations = 0`` still gives the paper's result. ``xs`` is the scaled
    x0 (its dropouts filled from x1 for the pilot; x1 there is the despiked level the
    vote's filling took, so ``long_median``, the vote's running median over ``window``,
    is the first pilot); ``step3`` Step 3's filter settings (the passes adapt the pilot
    on Step 3's low-pass)."""
    shrunk, shrink, low_shrunk = x1s, False, np.empty(0)
    if ran and p.robust_floor_subtraction > 0:
        shrunk, shrink = subtract_noise_floor(x1s, fs_hz, p.f_low_hz, p.f_high_hz,
                                              p.robust_floor_subtraction), True
    if p.robust_wiener_passes > 0 and wiener.applies(
            window, robust.candidate_windows(fs_hz, p.f_high_hz)):
        low, low_zi, _, _, pad, *_ = step3
        _, _, g0, g1 = bins(x1s.shape[0], fs_hz, p.f_low_hz, p.f_high_hz)
        filled = np.where(np.isnan(xs), x1s, xs)
        (shrunk, low_shrunk), shrink = wiener.wiener_kernel(
            shrunk, filled, long_median, window,
            wiener.pilot_windows(fs_hz, p.f_high_hz), low, low_zi, pad,
            p.robust_wiener_passes, g0, g1), True
    return shrunk, shrink, low_shrunk


def _separate_stepwise(x0: np.ndarray, fs_hz: float, p: SeparationParams,
                       scale: float) -> Separation:
    """Steps 1-3 (and the refinement) one module at a time: every case."""
    xs = x0 / scale
    labelled = label_spikes(xs, p.spike_percent)
    impute = arima.impute_statsmodels if p.arima_backend == "statsmodels" else arima.impute_numba
    x1s, model_f, model_b = impute(xs, labelled, p.ar_order, p.diff_order, p.ma_order)
    ran, window, long_median = False, 0, np.empty(0)
    if p.method == "robust":
        refined, kept, window, long_median = robust.refine_with_window(
            xs, x1s, fs_hz, p.f_high_hz, p.filter_order, p.robust_threshold,
            p.robust_iterations, p.robust_min_kurtosis)
        if kept is not None:  # the refinement ran: the samples it changed are the labels
            x1s, labelled, ran = refined, ~(refined == xs), True  # (NaN != anything)
    x1s = np.ascontiguousarray(x1s)
    step3 = step3_settings(fs_hz, p.f_low_hz, p.f_high_hz, p.filter_order, x1s.shape[0])
    shrunk, shrink, low_shrunk = _shrunk(x1s, xs, fs_hz, p, ran, window, long_median,
                                         step3)
    x2s, xi2s = step3_kernel(x1s, shrunk, shrink, low_shrunk, *step3)
    parts = _fused.scaled_parts(x0, x1s, x2s, xi2s, labelled, scale)
    return _frozen_result(x0, *parts, labelled, p, fs_hz, _rescaled(model_f, scale),
                          _rescaled(model_b, scale))


def make_result(raw, imputed, vibration, small_spikes, labelled, params, fs_hz,
                arima_forward=None, arima_backward=None) -> Separation:
    """A read-only :class:`Separation` with xi1 = x0 - x1 and xi = xi1 + xi2 (saturating
    at +-the largest float, see :func:`~railldv.separation._fused.scaled_parts`)."""
    f64 = np.float64
    large, noise = _fused.noise_parts(np.ascontiguousarray(raw, f64),
                                      np.ascontiguousarray(imputed, f64),
                                      np.ascontiguousarray(small_spikes, f64))
    return _frozen_result(raw.copy(), imputed, vibration, small_spikes, large, noise, labelled,
                          params, fs_hz, arima_forward, arima_backward)


def _frozen_result(raw, imputed, vibration, small_spikes, large, noise, labelled, params,
                   fs_hz, arima_forward, arima_backward) -> Separation:
    """The :class:`Separation` of these arrays, made read-only (``raw`` is not copied)."""
    for arr in (raw, imputed, vibration, small_spikes, large, noise, labelled):
        arr.setflags(write=False)
    return Separation(raw, imputed, vibration, large, small_spikes, noise, labelled, params,
                      float(fs_hz), arima_forward, arima_backward)


def _frozen_instance(cls: type, values: tuple) -> Any:
    """``cls(*values)`` for a frozen dataclass without ``__post_init__``, given every field
    in order, without its ``__init__``. That sets each field through
    ``object.__setattr__``: 3.5 us for a Separation and 3 us for an ArimaModel against about
    1 us here (measured), and the one-call path builds three per segment
    (tests/separation/test_fused.py checks them against the constructor's)."""
    obj = object.__new__(cls)
    obj.__dict__.update(zip(_FIELD_NAMES[cls], values, strict=True))
    return obj


_FIELD_NAMES = {cls: tuple(f.name for f in fields(cls)) for cls in (Separation, arima.ArimaModel)}


def _rescaled(model: arima.ArimaModel, scale: float) -> arima.ArimaModel:
    # the constructor, not dataclasses.replace (which costs about 10 us a call)
    return arima.ArimaModel(model.ar, model.ma, model.diff_order, model.sigma2, model.mean,
                            model.status, scale)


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
    x0, p, fs, n_finite, largest = prepare_scanned(x, fs_hz, params, minimum_length)
    return _separate_one(x0, fs, p, n_finite, largest)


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
    checked, p, fs, scans = prepare_batch(segments, fs_hz, params, minimum_length)
    return [_separate_one(seg, fs, p, *scan) for seg, scan in zip(checked, scans, strict=True)]
