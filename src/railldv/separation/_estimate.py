"""Numba kernels: fast ARIMA(p, d, q) estimation (Hannan-Rissanen from moments).

The estimator works on second moments only, so missing samples (NaN dropouts)
cost nothing extra and the fit is exactly invariant under time reversal:

1. u = Delta^d x (differences that involve a missing sample are missing;
   for d = 0 the mean of the available samples is removed).
2. Autocovariances gamma(k) from all available pairs, gamma(k) = S_k / n_k
   (unbiased); if that sequence is not positive definite (checked by
   Levinson-Durbin), the positive semi-definite S_k / n_0 is used instead.
3. Hannan-Rissanen: a long AR(L), L = 2 (p + q), by Levinson-Durbin gives
   the innovations eps = pi(B) u; then the least-squares regression of u_t on
   u_{t-1..t-p} and eps_{t-1..t-q} is solved from its normal equations, whose
   entries are all linear or quadratic in gamma (no residual series is
   formed). For q = 0 this is Yule-Walker.
4. The AR polynomial is made stationary and the MA polynomial invertible:
   reciprocal roots outside the unit circle are reflected (1/conj(root): same
   spectrum shape, the MA scale goes into sigma^2), then any of modulus above
   ``MAX_AR_ROOT`` / ``MAX_MA_ROOT`` is shrunk radially onto that circle.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_AR_ROOT = 0.999
MAX_MA_ROOT = 0.99

STATUS_OK = 0
STATUS_BIASED_ACF = 1  # the unbiased autocovariance was not positive definite
STATUS_DEGENERATE = 2  # no variation (constant signal): random-walk / mean model
STATUS_CONSTRAINED = 4  # roots were reflected or shrunk


def long_ar_order(p: int, q: int) -> int:
    """Order L of the long autoregression of the Hannan-Rissanen first stage."""
    return 2 * (p + q) if q > 0 else 0


def n_autocov_lags(p: int, q: int) -> int:
    """Number of autocovariance lags (0..n-1) the estimator uses."""
    return max(long_ar_order(p, q) + q, p) + 1


@njit(cache=True)
def difference(x, finite, d):
    """Delta^d x and its availability; for d = 0 the available mean is removed."""
    w = x.copy()
    ok = finite.copy()
    for _ in range(d):
        n = w.shape[0]
        w2 = np.empty(n - 1)
        ok2 = np.empty(n - 1, dtype=np.bool_)
        for t in range(n - 1):
            ok2[t] = ok[t] and ok[t + 1]
            w2[t] = w[t + 1] - w[t] if ok2[t] else 0.0
        w, ok = w2, ok2
    mean = 0.0
    if d == 0:
        count = 0
        for t in range(w.shape[0]):
            if ok[t]:
                mean += w[t]
                count += 1
        mean = mean / count if count > 0 else 0.0
    for t in range(w.shape[0]):
        w[t] = w[t] - mean if ok[t] else 0.0
    return w, ok, mean


@njit(cache=True)
def lagged_products(w, ok, n_lags):
    """S_k = sum_t w_t w_{t-k} over available pairs (w is zero where missing) and n_k."""
    n = w.shape[0]
    sums = np.zeros(n_lags)
    counts = np.zeros(n_lags)
    okf = np.empty(n)
    for t in range(n):
        okf[t] = 1.0 if ok[t] else 0.0
    for k in range(min(n_lags, n)):
        s = 0.0
        c = 0.0
        for t in range(k, n):
            s += w[t] * w[t - k]
            c += okf[t] * okf[t - k]
        sums[k] = s
        counts[k] = c
    return sums, counts


@njit(cache=True)
def levinson(gamma, order):
    """Levinson-Durbin: AR(order) coefficients, error variance, positive-definite flag."""
    a = np.zeros(order)
    prev = np.zeros(order)
    err = gamma[0]
    if not err > 0:
        return a, err, False
    for k in range(order):
        acc = gamma[k + 1]
        for i in range(k):
            acc -= a[i] * gamma[k - i]
        kappa = acc / err
        if not abs(kappa) < 1.0:
            return a, err, False
        prev[:k] = a[:k]
        a[k] = kappa
        for i in range(k):
            a[i] = prev[i] - kappa * prev[k - 1 - i]
        err *= 1.0 - kappa * kappa
    return a, err, err > 0


@njit(cache=True)
def autocovariance(w, ok, n_lags):
    """Pairwise autocovariance, unbiased if positive definite, else biased; and a status."""
    sums, counts = lagged_products(w, ok, n_lags)
    gamma = np.zeros(n_lags)
    for k in range(n_lags):
        gamma[k] = sums[k] / counts[k] if counts[k] > 0 else 0.0
    _, _, pd = levinson(gamma, n_lags - 1)
    if pd:
        return gamma, STATUS_OK
    n0 = counts[0] if counts[0] > 0 else 1.0
    for k in range(n_lags):
        gamma[k] = sums[k] / n0
    return gamma, STATUS_BIASED_ACF


@njit(cache=True)
def _acov_at(gamma, k):
    k = abs(k)
    return gamma[k] if k < gamma.shape[0] else 0.0


@njit(cache=True)
def hannan_rissanen(gamma, p, q, long_order):
    """(phi, theta, sigma2, ok) from autocovariances (see the module docstring)."""
    phi = np.zeros(p)
    theta = np.zeros(q)
    if q == 0:
        if p == 0:
            return phi, theta, gamma[0], gamma[0] > 0
        a, err, pd = levinson(gamma, p)
        return a, theta, err, pd
    a, _, pd = levinson(gamma, long_order)
    if not pd:
        return phi, theta, gamma[0], False
    pi = np.empty(long_order + 1)
    pi[0] = 1.0
    for k in range(long_order):
        pi[k + 1] = -a[k]
    # b_cross[m + p] = E[u_{t-i} eps_{t-j}] with m = j - i, -p <= m <= q
    b_cross = np.zeros(p + q + 1)
    for m in range(-p, q + 1):
        acc = 0.0
        for k in range(long_order + 1):
            acc += pi[k] * _acov_at(gamma, m + k)
        b_cross[m + p] = acc
    c_eps = np.zeros(q)  # E[eps_t eps_{t-m}], m = 0..q-1
    for m in range(q):
        acc = 0.0
        for k in range(long_order + 1):
            for k2 in range(long_order + 1):
                acc += pi[k] * pi[k2] * _acov_at(gamma, m + k - k2)
        c_eps[m] = acc
    n = p + q
    mat = np.zeros((n, n))
    rhs = np.zeros(n)
    for i in range(p):
        for i2 in range(p):
            mat[i, i2] = _acov_at(gamma, i - i2)
        for j in range(q):
            mat[i, p + j] = b_cross[(j + 1) - (i + 1) + p]
            mat[p + j, i] = mat[i, p + j]
        rhs[i] = _acov_at(gamma, i + 1)
    for j in range(q):
        for j2 in range(q):
            mat[p + j, p + j2] = c_eps[abs(j - j2)]
        rhs[p + j] = b_cross[(j + 1) + p]
    load = 1e-10 * (gamma[0] + c_eps[0])
    for i in range(n):
        mat[i, i] += load
    coef = np.linalg.solve(mat, rhs)
    sigma2 = gamma[0]
    for i in range(n):
        sigma2 -= coef[i] * rhs[i]
    phi[:] = coef[:p]
    theta[:] = coef[p:]
    ok = sigma2 > 0
    for i in range(n):
        ok = ok and np.isfinite(coef[i])
    return phi, theta, sigma2, ok


@njit(cache=True)
def _max_root_below(c, rho):
    """True if all reciprocal roots of 1 - sum c_i z^i have modulus < rho (Schur-Cohn)."""
    k_max = c.shape[0]
    a = np.empty(k_max)
    scale = 1.0
    for i in range(k_max):
        scale /= rho
        a[i] = c[i] * scale
    for k in range(k_max, 0, -1):
        kappa = a[k - 1]
        if not abs(kappa) < 1.0:
            return False
        denom = 1.0 - kappa * kappa
        b = a[: k - 1].copy()
        for i in range(k - 1):
            a[i] = (b[i] + kappa * b[k - 2 - i]) / denom
    return True


@njit(cache=True)
def _reciprocal_roots(c):
    """Reciprocal roots of 1 - sum c_i z^i: eigenvalues of the companion matrix."""
    k = c.shape[0]
    comp = np.zeros((k, k), dtype=np.complex128)
    for i in range(k):
        comp[0, i] = c[i]
    for i in range(1, k):
        comp[i, i - 1] = 1.0
    return np.linalg.eigvals(comp)


@njit(cache=True)
def _from_reciprocal_roots(roots):
    """c of 1 - sum c_i z^i = prod (1 - root z), real part."""
    k = roots.shape[0]
    poly = np.zeros(k + 1, dtype=np.complex128)
    poly[0] = 1.0
    for r in roots:
        for i in range(k, 0, -1):
            poly[i] = poly[i] - r * poly[i - 1]
    c = np.empty(k)
    for i in range(k):
        c[i] = -poly[i + 1].real
    return c


@njit(cache=True)
def constrain(c, rho):
    """Reflect reciprocal roots of 1 - sum c_i z^i outside the unit circle and shrink
    those above ``rho``; returns (c', variance factor of the reflections, changed)."""
    if c.shape[0] == 0 or _max_root_below(c, rho):
        return c.copy(), 1.0, False
    roots = _reciprocal_roots(c)
    factor = 1.0
    for i in range(roots.shape[0]):
        mag = abs(roots[i])
        if mag > 1.0:
            roots[i] = 1.0 / np.conj(roots[i])
            factor *= mag * mag
            mag = 1.0 / mag
        if mag > rho:
            roots[i] = roots[i] * (rho / mag)
    return _from_reciprocal_roots(roots), factor, True


@njit(cache=True)
def fit_arima(x, finite, p, d, q, long_order, n_lags):
    """Fit ARIMA(p, d, q) to the available samples of x.

    Returns (phi, theta, sigma2, mean, status); ``mean`` is the removed mean
    (d = 0) or 0. On a degenerate signal (no variation) the model is
    phi = theta = 0, sigma2 = 1, which predicts the last value (d >= 1) or
    the mean (d = 0) - exact for a constant signal.
    """
    w, ok, mean = difference(x, finite, d)
    gamma, status = autocovariance(w, ok, n_lags)
    scale = gamma[0]
    if not scale > 1e-300 or not np.isfinite(scale):
        return np.zeros(p), np.zeros(q), 1.0, mean, STATUS_DEGENERATE
    for k in range(n_lags):
        gamma[k] /= scale  # unit variance: conditioning, and sigma2 relative
    phi, theta, sigma2, good = hannan_rissanen(gamma, p, q, long_order)
    if not good:
        # Not identifiable from these moments: fall back to the AR part alone.
        a, err, pd = levinson(gamma, p)
        phi = a if pd else np.zeros(p)
        theta = np.zeros(q)
        sigma2 = err if (pd and err > 0) else 1.0
        status |= STATUS_DEGENERATE
    phi, _, changed_ar = constrain(phi, MAX_AR_ROOT)
    # MA polynomial 1 + sum theta_j z^j = 1 - sum (-theta_j) z^j
    neg, factor, changed_ma = constrain(-theta, MAX_MA_ROOT)
    theta = -neg
    sigma2 *= factor
    if changed_ar or changed_ma:
        status |= STATUS_CONSTRAINED
    return phi, theta, sigma2 * scale, mean, status
