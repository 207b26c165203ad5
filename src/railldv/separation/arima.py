"""Step 2: ARIMA models and sequential imputation of the labelled samples (Section 3.1).

Training: the model is trained on the raw signal x0, as the paper says
("train the ARIMA model with x0(t)"); NaN dropouts are bridged by linear
interpolation for the training only. (Training with the labelled samples
left out was tried as well: on our spiky test signals it separated worse.)

Replacement: the labelled samples are replaced sequentially by the model's
one-step predictions. In the forward direction the replacement of x_t is the
exact conditional mean E[x_t | unlabelled x_s, s < t] under the model,
computed by the Kalman filter of :mod:`railldv.separation._kalman`; labelled
samples are missing observations, so later predictions use the earlier
replacements through the filter's state. The same is done on the reversed
signal with a model trained on the reversed signal, and the two are
averaged: x1 = (forward + backward) / 2 at labelled samples, x1 = x0
elsewhere. Where one direction has no information (before its first run of
d unlabelled samples) the other is used alone.

Backends:

- ``"numba"`` (default): Hannan-Rissanen least squares with one Gauss-Newton
  step (:mod:`railldv.separation._estimate`), fitted on x0 and, separately, on
  the reversed x0.
- ``"statsmodels"``: exact Gaussian maximum likelihood by
  ``statsmodels.tsa.arima.model.ARIMA`` fitted on x0 and, separately, on the
  reversed x0; predictions from ``results.apply`` on the series with NaN at
  the labelled samples.

Stability: the AR part is made stationary and the MA part invertible (reflect,
then shrink roots; see ``_estimate``), and the filter carries the uncertainty
of every replaced sample, so an innovation computed next to a replaced sample
is weighted by what is actually known instead of being fed back at full
weight. Replacements are therefore the model's own (bounded) forecasts for any
label pattern; over very long gaps they relax towards the level the model
extrapolates to (with d = 2, a linear trend).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from railldv.errors import InputSignalError, InvalidParameterError
from railldv.separation import _estimate, _kalman

NO_RUN_MESSAGE = (
    "cannot impute: the segment has no run of diff_order consecutive unlabelled finite "
    "samples; lower spike_percent or diff_order"
)


@dataclass(frozen=True)
class ArimaModel:
    """A fitted ARIMA(p, d, q) of y = x / scale:
    (1 - sum phi_i B^i)(1 - B)^d (y_t - mean) = (1 + sum theta_j B^j) eps_t,
    Var(eps_t) = sigma2 (``mean`` and ``sigma2`` in units of y).

    ``separate`` fits each segment divided by its largest absolute value and
    records that divisor as ``scale``; ``status`` holds the estimator's flags
    (``railldv.separation._estimate.STATUS_*``).
    """

    ar: np.ndarray
    ma: np.ndarray
    diff_order: int
    sigma2: float
    mean: float = 0.0
    status: int = 0
    scale: float = 1.0

    @property
    def order(self) -> tuple[int, int, int]:
        return (self.ar.shape[0], self.diff_order, self.ma.shape[0])


def minimum_length(ar_order: int, diff_order: int, ma_order: int) -> int:
    """Shortest segment the ARIMA step accepts: d + 3 max(L, p) + q + 1 samples with the
    long-AR order L = 2 (p + q) (q > 0) or 0 (q = 0): 129 for ARIMA(20, 1, 1)."""
    return _estimate.minimum_rows(ar_order, diff_order, ma_order)


def check_orders(ar_order: int, diff_order: int, ma_order: int) -> None:
    for name, value, hi in (("ar_order", ar_order, 200), ("diff_order", diff_order, 2),
                            ("ma_order", ma_order, 10)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or not (
            0 <= value <= hi
        ):
            raise InvalidParameterError(f"{name} must be an integer in [0, {hi}], got {value!r}")


def fit_arima(x: np.ndarray, ar_order: int, diff_order: int, ma_order: int) -> ArimaModel:
    """Fit ARIMA(p, d, q) to ``x`` with our estimator (numba backend).

    NaN samples (dropouts) are bridged by linear interpolation for the fit only.
    """
    check_orders(ar_order, diff_order, ma_order)
    x = np.ascontiguousarray(x, dtype=float)
    finite = np.isfinite(x)
    if not finite.all():
        if finite.sum() < 2:
            raise InputSignalError("cannot fit an ARIMA model to fewer than 2 finite samples")
        idx = np.arange(x.shape[0])
        x = np.interp(idx, idx[finite], x[finite])
    if x.shape[0] < minimum_length(ar_order, diff_order, ma_order):
        raise InputSignalError(
            f"ARIMA({ar_order}, {diff_order}, {ma_order}) needs at least "
            f"{minimum_length(ar_order, diff_order, ma_order)} samples, got {x.shape[0]}"
        )
    phi, theta, sigma2, mean, status = _estimate.fit_arima(x, ar_order, diff_order, ma_order)
    return ArimaModel(phi, theta, diff_order, float(sigma2), float(mean), int(status))


def one_step_predictions(
    x: np.ndarray, observed: np.ndarray, model: ArimaModel
) -> tuple[np.ndarray, np.ndarray]:
    """E[x_t | observed x_s, s < t] for every t, and whether any information was there."""
    x = np.ascontiguousarray(x, dtype=float)
    observed = np.ascontiguousarray(observed, dtype=bool)
    pred = np.empty(x.shape[0])
    informed = np.empty(x.shape[0], dtype=bool)
    xs = np.where(observed, x - model.mean, 0.0)
    _kalman.predict_one_step(xs, observed, model.ar, model.ma, model.sigma2,
                             model.diff_order, pred, informed)
    pred += model.mean
    return pred, informed


def combine(x, labelled, forward, forward_ok, backward, backward_ok) -> np.ndarray:
    """x1: x0 where unlabelled; the mean of both directions where labelled (one if the
    other had no information)."""
    both = forward_ok & backward_ok
    value = np.where(both, 0.5 * (forward + backward), np.where(forward_ok, forward, backward))
    if np.any(labelled & ~(forward_ok | backward_ok)):
        raise InputSignalError(NO_RUN_MESSAGE)
    return np.where(labelled, value, x)


def impute_numba(x: np.ndarray, labelled: np.ndarray, ar_order: int, diff_order: int,
                 ma_order: int) -> tuple[np.ndarray, ArimaModel, ArimaModel]:
    """Step 2 with our estimator: (x1, forward model, backward model)."""
    x = np.ascontiguousarray(x, dtype=float)
    forward = fit_arima(x, ar_order, diff_order, ma_order)
    backward = fit_arima(x[::-1], ar_order, diff_order, ma_order)
    x1 = np.empty(x.shape[0])
    n_lost = _kalman.impute_bidirectional(
        x, np.ascontiguousarray(labelled, dtype=bool), forward.ar, forward.ma, forward.sigma2,
        backward.ar, backward.ma, backward.sigma2, diff_order, forward.mean, x1,
    )
    if n_lost:
        raise InputSignalError(NO_RUN_MESSAGE)
    return x1, forward, backward


def _import_statsmodels_arima():
    try:
        from statsmodels.tsa.arima.model import ARIMA
    except ImportError:  # pragma: no cover - depends on the environment
        raise InvalidParameterError(
            "arima_backend='statsmodels' needs statsmodels: pip install 'railldv[statsmodels]' "
            "or use arima_backend='numba'"
        ) from None
    return ARIMA


def _statsmodels_direction(x, labelled, order):
    ARIMA = _import_statsmodels_arima()
    trend = "c" if order[1] == 0 else "n"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # convergence chatter; the fit is still the MLE found
        result = ARIMA(x, order=order, trend=trend).fit()
        masked = np.where(labelled, np.nan, x)
        pred = np.asarray(result.apply(masked).predict())
    params = np.asarray(result.params)
    offset = 1 if trend == "c" else 0
    p, d, q = order
    model = ArimaModel(
        params[offset : offset + p].copy(), params[offset + p : offset + p + q].copy(), d,
        float(params[-1]), float(params[0]) if trend == "c" else 0.0, 0,
    )
    informed = np.ones(x.shape[0], dtype=bool)
    if d > 0:
        start = int(np.argmax(~labelled & np.isfinite(x)))
        informed[: start + d] = False
    return pred, informed, model


def impute_statsmodels(x: np.ndarray, labelled: np.ndarray, ar_order: int, diff_order: int,
                       ma_order: int) -> tuple[np.ndarray, ArimaModel, ArimaModel]:
    """Step 2 by exact MLE (statsmodels), trained forwards and, separately, backwards."""
    order = (ar_order, diff_order, ma_order)
    fwd, fwd_ok, fwd_model = _statsmodels_direction(x, labelled, order)
    bwd, bwd_ok, bwd_model = _statsmodels_direction(x[::-1].copy(), labelled[::-1], order)
    x1 = combine(x, labelled, fwd, fwd_ok, bwd[::-1], bwd_ok[::-1])
    return x1, fwd_model, bwd_model
