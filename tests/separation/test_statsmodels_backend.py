"""The statsmodels backend of Step 2 reads the fitted ARMA back correctly (d = 0, with a mean)."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.separation.arima import impute_statsmodels

AR, MA, MEAN, SIGMA = (0.5, -0.3), (0.4,), 2.0, 0.5


def _arma(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    e = SIGMA * rng.standard_normal(n + 200)
    y = np.zeros(n + 200)
    for t in range(2, n + 200):
        y[t] = AR[0] * y[t - 1] + AR[1] * y[t - 2] + e[t] + MA[0] * e[t - 1]
    return MEAN + y[200:]


def test_arma_coefficients_mean_and_variance_of_the_generating_process():
    pytest.importorskip("statsmodels")
    n = 3000
    x = _arma(n, 7)
    labelled = np.zeros(n, dtype=bool)
    labelled[[0, 1500, 2999]] = True
    x1, forwards, backwards = impute_statsmodels(x, labelled, 2, 0, 1)
    # a Gaussian ARMA reversed in time is the same ARMA, so both directions find it;
    # tolerances are ~3 standard errors at n = 3000
    for model in (forwards, backwards):
        np.testing.assert_allclose(model.ar, AR, atol=0.06)
        np.testing.assert_allclose(model.ma, MA, atol=0.06)
        assert model.diff_order == 0
        assert abs(model.mean - MEAN) < 0.1
        assert abs(model.sigma2 - SIGMA**2) < 0.03
    np.testing.assert_array_equal(x1[~labelled], x[~labelled])
    # the replaced samples are predictions: within a few innovations of the series
    assert np.all(np.abs(x1[labelled] - MEAN) < 4 * np.std(x))
