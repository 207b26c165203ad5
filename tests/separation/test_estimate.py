"""Our ARIMA estimator against statsmodels' exact MLE, root constraints, lagged products."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from railldv.errors import InputSignalError
from railldv.separation import _estimate, arima
from railldv.separation.spikes import label_spikes

sys.path.insert(0, str(Path(__file__).parent))
from _separation_signals import simulate_arima, sleeper_signal


def _statsmodels_fit(x, order):
    from statsmodels.tsa.arima.model import ARIMA

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return ARIMA(x, order=order, trend="c" if order[1] == 0 else "n").fit()


@pytest.mark.parametrize(
    ("ar", "ma", "d"),
    [([0.5, -0.3], [0.4], 1), ([1.95, -0.9604], [0.3], 1), ([0.3], [-0.8], 1),
     ([0.5], [0.4, -0.3], 1), ([0.5, 0.2], [], 1), ([0.7], [0.3], 0)],
    ids=["arima211", "resonant", "ma-0.8", "arima112", "arima210", "arma11"],
)
def test_coefficients_agree_with_statsmodels_within_sampling_error(ar, ma, d):
    x = simulate_arima(ar, ma, d, 2000, seed=11) + (3.0 if d == 0 else 0.0)
    order = (len(ar), d, len(ma))
    ours = arima.fit_arima(x, *order)
    ref = _statsmodels_fit(x, order)
    offset = 1 if d == 0 else 0
    k = len(ar) + len(ma)
    z = (np.r_[ours.ar, ours.ma] - ref.params[offset : offset + k]) / ref.bse[offset : offset + k]
    assert np.max(np.abs(z)) < 1.0, z  # well inside one standard error of the MLE
    assert ours.sigma2 == pytest.approx(ref.params[-1], rel=0.02)
    if d == 0:
        assert ours.mean == pytest.approx(ref.params[0], abs=3 * ref.bse[0])


def _gap_to_statsmodels(x, orders):
    """RMS difference of our imputed values from statsmodels' exact-MLE ones, relative
    to the RMS size of statsmodels' replacements (25 % labels)."""
    labelled = label_spikes(x, 25)
    ours, _, _ = arima.impute_numba(x, labelled, *orders)
    ref, _, _ = arima.impute_statsmodels(x, labelled, *orders)
    correction = np.sqrt(np.mean((x - ref)[labelled] ** 2))
    return np.sqrt(np.mean((ours - ref)[labelled] ** 2)) / correction


def test_imputations_agree_with_statsmodels_on_a_simulated_arima():
    gap = _gap_to_statsmodels(simulate_arima([0.5, -0.3], [0.4], 1, 1000, seed=5), (2, 1, 1))
    assert gap < 0.01, gap  # measured: 0.13 %


@pytest.mark.slow
def test_default_orders_on_a_sleeper_signal_agree_with_statsmodels():
    """ARIMA(20, 1, 1) on a 720-sample spiky segment: the imputed values differ from the
    exact-MLE ones by a few per cent of the replacement size."""
    vib, noise = sleeper_signal(720, 0)
    gap = _gap_to_statsmodels((vib + noise) / np.max(np.abs(vib + noise)), (20, 1, 1))
    assert gap < 0.03, gap  # measured: 0.7 %


def _reciprocal_root_moduli(c):
    return np.abs(np.roots(np.r_[1.0, -np.asarray(c)])) if len(c) else np.zeros(0)


@pytest.mark.parametrize("coef", [[1.2], [2.5, -1.5], [0.5, 0.6], [1.999, -0.9995],
                                  [0.1, 0.2, 0.3, 0.4, 0.5]])
def test_constrain_makes_polynomials_stationary(coef):
    out, factor, changed = _estimate.constrain(np.array(coef, float), 0.99)
    assert changed
    assert np.all(_reciprocal_root_moduli(out) <= 0.99 + 1e-9)
    assert factor >= 1.0


def test_reflection_keeps_the_ma_spectrum():
    # theta = 2 (root outside) and theta = 0.5 with sigma2 x 4 are the same process.
    neg, factor, _ = _estimate.constrain(np.array([-2.0]), 0.99)
    assert -neg[0] == pytest.approx(0.5)
    assert factor == pytest.approx(4.0)


def test_stationary_polynomials_are_left_alone():
    coef = np.array([0.5, -0.3])
    out, factor, changed = _estimate.constrain(coef, 0.99)
    assert not changed and factor == 1.0 and np.array_equal(out, coef)


def test_lag_gram_equals_brute_force():
    rng = np.random.default_rng(0)
    a, b = rng.standard_normal(60), rng.standard_normal(60)
    t0 = 7
    g = _estimate.lag_gram(a, b, 4, 6, t0, False)
    brute = np.array([[sum(a[t - i] * b[t - j] for t in range(t0, 60)) for j in range(7)]
                      for i in range(5)])
    assert np.allclose(g, brute, rtol=1e-12, atol=1e-12)
    assert np.allclose(_estimate.lag_gram(a, a, 6, 6, t0, True),
                       _estimate.lag_gram(a, a.copy(), 6, 6, t0, False), rtol=1e-12, atol=1e-12)




@pytest.mark.parametrize("lags", [1, 3, 4, 21, 43])
@pytest.mark.parametrize("n_series", [1, 3])
def test_lag_products_equal_numpy_dot_products(lags, n_series):
    rng = np.random.default_rng(lags)
    x, v = rng.standard_normal((3, 500)), rng.standard_normal(500)
    t0 = 50
    got = _estimate.lag_products(x[0], x[1], x[2], v, t0, lags, n_series)
    for j in range(n_series):
        expected = [np.dot(x[j, t0:], v[t0 - lag : 500 - lag]) for lag in range(lags)]
        assert np.allclose(got[j], expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("p", [3, 8, 20, 42])
def test_ar_residuals_equal_a_convolution(p):
    rng = np.random.default_rng(p)
    u, a = rng.standard_normal(400), rng.standard_normal(p) * 0.1
    expected = u - np.convolve(u, np.r_[0.0, a])[:400]
    expected[:p] = 0.0
    assert np.allclose(_estimate.ar_residuals(u, a, p), expected, rtol=1e-12, atol=1e-12)



@pytest.mark.parametrize(("n", "p"), [(5, 21), (9, 8), (400, 7), (400, 21), (400, 30)])
def test_ar_part_equals_a_convolution(n, p):
    from railldv.separation._lagged import ar_part

    rng = np.random.default_rng(n + p)
    x, a = rng.standard_normal(n), rng.standard_normal(p)
    expected = np.convolve(x, np.r_[0.0, a])[:n]  # sum_{i >= 1} a_i x_{t-i}
    assert np.allclose(ar_part(x, a), expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("theta", [[0.6], [-0.95], [0.5, -0.3], []])
def test_filters_of_the_gauss_newton_step_equal_scipy_lfilter(theta):
    from scipy import signal

    rng = np.random.default_rng(len(theta))
    u, phi = rng.standard_normal(400), np.array([0.4, -0.2, 0.1])
    theta = np.array(theta, float)
    ma = np.r_[1.0, theta]  # theta(B) y = s  <=>  lfilter([1], theta(B), s)
    assert np.allclose(_estimate.inverse_ma_filter(u, theta), signal.lfilter([1.0], ma, u),
                       rtol=1e-12, atol=1e-12)
    r = np.r_[np.zeros(3), u[3:] - signal.lfilter(np.r_[0.0, phi], [1.0], u)[3:]]
    eps, v, eta, ss = _estimate._gauss_newton_series(u, phi, theta, 10)
    assert np.allclose(eps, signal.lfilter([1.0], ma, r), rtol=1e-12, atol=1e-12)
    assert np.allclose(v, signal.lfilter([1.0], ma, u), rtol=1e-12, atol=1e-12)
    assert np.allclose(eta, signal.lfilter([1.0], np.convolve(ma, ma), r), rtol=1e-12,
                       atol=1e-12)
    expected_ss = float(np.sum(signal.lfilter([1.0], ma, r)[10:] ** 2))
    assert ss == pytest.approx(expected_ss, rel=1e-12)
    assert _estimate._css(u, phi, theta, 10) == pytest.approx(expected_ss, rel=1e-12)


def test_constant_signal_gives_the_degenerate_model():
    model = arima.fit_arima(np.full(300, 2.5), 20, 1, 1)
    assert model.status & _estimate.STATUS_DEGENERATE
    x1, _, _ = arima.impute_numba(np.full(300, 2.5), label_spikes(np.full(300, 2.5), 25), 20, 1, 1)
    assert np.allclose(x1, 2.5)


def test_dropouts_are_bridged_for_the_fit():
    x = simulate_arima([0.5, -0.3], [0.4], 1, 3000, seed=8)
    holes = x.copy()
    holes[np.arange(100, 3000, 97)] = np.nan
    a, b = arima.fit_arima(x, 2, 1, 1), arima.fit_arima(holes, 2, 1, 1)
    assert np.allclose(np.r_[a.ar, a.ma], np.r_[b.ar, b.ma], atol=0.05)


def test_too_short_for_the_orders():
    assert arima.minimum_length(20, 1, 1) == 129
    with pytest.raises(InputSignalError, match="at least 129"):
        arima.fit_arima(np.random.default_rng(0).standard_normal(128), 20, 1, 1)
