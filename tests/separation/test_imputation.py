"""Step 2: the missing-data Kalman predictions equal statsmodels'; stable for any labels;
better than linear interpolation on a series with known ARIMA dynamics."""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from railldv.separation import _arma_prior, _estimate, _kalman, arima
from railldv.separation.spikes import label_spikes

sys.path.insert(0, str(Path(__file__).parent))
from _separation_signals import simulate_arima, sleeper_signal


def _statsmodels_predictions(x, observed, ar, ma, d):
    from statsmodels.tsa.arima.model import ARIMA

    masked = np.where(observed, x, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = ARIMA(masked, order=(len(ar), d, len(ma)), trend="n")
        return model.filter(np.r_[ar, ma, 1.0]).predict()


@pytest.mark.parametrize(
    ("ar", "ma", "d"),
    [([0.5, -0.3], [0.4], 1), ([0.9], [-0.7], 1), ([], [0.5], 1), ([0.3, 0.2], [], 1),
     ([0.6, -0.2], [0.3], 0), ([0.5], [0.3, 0.2], 2), ([0.15] * 5, [-0.5], 1)],
)
def test_predictions_equal_statsmodels_kalman_filter(ar, ma, d):
    """Same parameters, 30 % missing: E[x_t | observed x_<t] agrees with statsmodels
    (whose diffuse start is approximate, hence 1e-5)."""
    n = 300
    x = simulate_arima(ar, ma, d, n, seed=len(ar) * 10 + len(ma) + d)
    observed = np.random.default_rng(7).random(n) > 0.3
    observed[:2] = True
    pred, informed = arima.one_step_predictions(
        x, observed, arima.ArimaModel(np.array(ar, float), np.array(ma, float), d, 1.0)
    )
    expected = _statsmodels_predictions(x, observed, ar, ma, d)
    assert informed[d:].all() and not informed[:d].any()
    scale = np.std(x)
    assert np.max(np.abs(pred - expected)[d:]) < 1e-5 * scale


def test_predictions_do_not_depend_on_sigma2():
    x = simulate_arima([0.5], [0.3], 1, 200, seed=1)
    observed = np.arange(200) % 3 != 0
    m1 = arima.ArimaModel(np.array([0.5]), np.array([0.3]), 1, 1.0)
    m2 = arima.ArimaModel(np.array([0.5]), np.array([0.3]), 1, 1e-8)
    p1, _ = arima.one_step_predictions(x, observed, m1)
    p2, _ = arima.one_step_predictions(x, observed, m2)
    assert np.allclose(p1, p2, rtol=1e-9, atol=1e-12)


def _patterns(n, x):
    out = {}
    run = np.zeros(n, bool)
    run[n // 8 : 7 * n // 8] = True
    out["long run"] = run
    out["alternating"] = np.arange(n) % 2 == 0
    edges = np.zeros(n, bool)
    edges[: n // 5] = True
    edges[-n // 5 :] = True
    out["edges"] = edges
    few = np.ones(n, bool)
    few[[n // 3, n // 3 + 1, 2 * n // 3]] = False
    out["all but few"] = few
    out["Haar 25 %"] = label_spikes(x, 25)
    out["Haar 90 %"] = label_spikes(x, 90)
    out["two of three"] = np.arange(n) % 3 != 0
    return out


@pytest.mark.parametrize("order", [(20, 1, 1), (2, 1, 1), (3, 0, 2)])
@pytest.mark.parametrize("source", ["sleeper", "sleeper-high", "arima"])
def test_imputation_is_stable_for_adversarial_label_patterns(order, source):
    if source == "arima":
        x = simulate_arima([0.5, 0.3], [-0.9], 1, 720, seed=0)
    else:
        vib, noise = sleeper_signal(720, 0, "high" if source.endswith("high") else "low")
        x = vib + noise
    x = x / np.max(np.abs(x))
    for name, labelled in _patterns(x.shape[0], x).items():
        x1, _, _ = arima.impute_numba(x, labelled, *order)
        assert np.isfinite(x1).all(), name
        assert np.max(np.abs(x1)) < 3.0, (name, np.max(np.abs(x1)))
        assert np.array_equal(x1[~labelled], x[~labelled])


def test_constrained_model_near_unit_roots_stays_bounded():
    """The estimator's limits (AR root 0.999, MA root 0.99): every pattern stays bounded."""
    x = simulate_arima([0.5, 0.3], [-0.9], 1, 720, seed=0)
    x = x / np.max(np.abs(x))
    for ar, ma in (([0.999], [-0.99]), ([], [-0.99]), ([0.5], [0.99])):
        for name, labelled in _patterns(720, x).items():
            x1 = np.empty(720)
            ar_, ma_ = np.array(ar, float), np.array(ma, float)
            lost = _kalman.impute_bidirectional(x, labelled, ar_, ma_, 1.0, ar_, ma_, 1.0,
                                                1, 0.0, x1)
            assert lost == 0 and np.max(np.abs(x1)) < 3.0, (ar, ma, name)


def test_second_difference_needs_two_consecutive_observed_samples():
    from railldv.errors import InputSignalError

    x = simulate_arima([0.5], [0.2], 2, 300, seed=2)
    with pytest.raises(InputSignalError, match="consecutive"):
        arima.impute_numba(x, np.arange(300) % 2 == 0, 1, 2, 1)


def _errors_at(labelled, truth, *estimates):
    return [float(np.sqrt(np.mean((e - truth)[labelled] ** 2))) for e in estimates]


def test_recovers_removed_samples_better_than_linear_interpolation():
    """A smooth ARIMA(2,1,1) (differences oscillate with a ~60-sample period): the forward
    and backward halves each beat linear interpolation, and so does their mean."""
    ar, ma, n = [1.95, -0.9604], [0.3], 4000
    truth = simulate_arima(ar, ma, 1, n, seed=11)
    rng = np.random.default_rng(3)
    labelled = np.zeros(n, bool)
    pairs = rng.choice(np.arange(20, n // 2 - 20), n // 8, replace=False)
    labelled[2 * pairs] = labelled[2 * pairs + 1] = True
    model = arima.fit_arima(truth, 2, 1, 1)
    assert np.allclose(model.ar, ar, atol=0.05) and np.allclose(model.ma, ma, atol=0.07)
    fwd, _ = arima.one_step_predictions(truth, ~labelled, model)
    bwd_rev, _ = arima.one_step_predictions(truth[::-1], ~labelled[::-1], model)
    bwd = bwd_rev[::-1]
    both, _, _ = arima.impute_numba(truth, labelled, 2, 1, 1)
    idx = np.arange(n)
    linear = np.interp(idx, idx[~labelled], truth[~labelled])
    e_fwd, e_bwd, e_both, e_lin = _errors_at(labelled, truth, fwd, bwd, both, linear)
    assert e_fwd < 0.8 * e_lin and e_bwd < 0.8 * e_lin
    assert e_both < min(e_fwd, e_bwd)


def test_mean_is_restored_without_differencing():
    x = 5.0 + simulate_arima([0.7], [0.2], 0, 500, seed=4)
    labelled = label_spikes(x, 25)
    x1, model, _ = arima.impute_numba(x, labelled, 1, 0, 1)
    assert model.mean == pytest.approx(np.mean(x))
    assert abs(np.mean(x1[labelled]) - 5.0) < 0.5


def _dense_prior(xz, start, phi, theta, sigma2, d):
    """The filter's start written densely: the levels x_{T-d-j} as const + coef . z
    row by row from Delta^d x_{T-j} = u_{T-j}, then B cov_z B' as two matrix products,
    with the ARMA autocovariances from statsmodels."""
    from statsmodels.tsa.arima_process import arma_acovf

    p, q = len(phi), len(theta)
    nz = p + q
    gamma = arma_acovf(np.r_[1.0, -phi], np.r_[1.0, theta], max(p, 1), sigma2)
    psi = np.r_[1.0, _arma_prior.psi_weights(phi, theta, max(p, q) + 1)[1:]]
    cov_z = np.zeros((nz, nz))
    for i in range(p):
        for j in range(p):
            cov_z[i, j] = gamma[abs(i - j)]
        for j in range(i, q):
            cov_z[i, p + j] = cov_z[p + j, i] = sigma2 * psi[j - i]
    cov_z[p:, p:] = sigma2 * np.eye(q)
    binom = [(-1) ** k * math.comb(d, k) for k in range(d + 1)]
    big_t = start + d - 1
    const, coef = np.zeros(d + p), np.zeros((d + p, nz))
    const[:d] = xz[big_t - np.arange(d)]
    for j in range(p):
        unit = np.eye(nz)[j]
        const[j + d] = -sum(binom[k] * const[j + k] for k in range(d)) / binom[d]
        coef[j + d] = (unit - sum(binom[k] * coef[j + k] for k in range(d))) / binom[d]
    b = np.zeros((nz, nz))
    b[:p] = coef[d:]
    b[p:, p:] = np.eye(q)
    return np.r_[const[d:], np.zeros(q)], b @ cov_z @ b.T


@settings(max_examples=60, deadline=None)
@given(p=st.integers(0, 6), q=st.integers(0, 3), d=st.integers(0, 2),
       seed=st.integers(0, 2**16))
def test_the_filters_start_equals_its_dense_construction(p, q, d, seed):
    """initial_prior (running sums for the integration, Gaussian elimination for the
    autocovariances) equals the dense products with statsmodels' autocovariances: a sign
    of (-1)^d, a running sum off by one row, or a wrong pivot fails it."""
    rng = np.random.default_rng(seed)
    phi = _estimate.constrain(rng.normal(0.0, 0.5, p), 0.95)[0]
    theta = rng.normal(0.0, 0.5, q)
    if p + q == 0:
        return
    xz, start = rng.normal(size=40), int(rng.integers(0, 10))
    mean, cov = _arma_prior.initial_prior(xz, start, phi, theta, 1.7, d)
    ref_mean, ref_cov = _dense_prior(xz, start, phi, theta, 1.7, d)
    np.testing.assert_allclose(mean, ref_mean, rtol=1e-9, atol=1e-9 * np.abs(xz).max())
    np.testing.assert_allclose(cov, ref_cov, rtol=1e-9, atol=1e-9 * np.abs(ref_cov).max())
