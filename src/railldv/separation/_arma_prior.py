"""Numba kernels: the start of the missing-data ARIMA filter (:mod:`~railldv.separation._kalman`).

At its first run of d observed samples x_{start..T} the filter needs the Gaussian prior
of the earlier levels and innovations it cannot observe any more: the differenced
series u = Delta^d x is a stationary ARMA with known autocovariances (Brockwell & Davis,
Eq. 3.3.8), and the earlier levels are the known ones minus sums of u. This is that
prior, as statsmodels' exact diffuse initialisation gives it for the integrated part.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def psi_weights(phi, theta, n):
    """MA(infinity) weights psi_0..psi_{n-1} of the ARMA(phi, theta) model."""
    p = phi.shape[0]
    q = theta.shape[0]
    psi = np.zeros(n)
    if n == 0:
        return psi
    psi[0] = 1.0
    for j in range(1, n):
        acc = theta[j - 1] if j <= q else 0.0
        for i in range(1, min(j, p) + 1):
            acc += phi[i - 1] * psi[j - i]
        psi[j] = acc
    return psi


@njit(cache=True)
def arma_autocovariance(phi, theta, sigma2, n_lags):
    """gamma(0..n_lags-1) of a stationary ARMA (Brockwell & Davis, Eq. 3.3.8)."""
    p = phi.shape[0]
    q = theta.shape[0]
    psi = psi_weights(phi, theta, q + 1)
    rhs_len = max(p + 1, n_lags)
    rhs = np.zeros(rhs_len)
    for k in range(min(q, rhs_len - 1) + 1):
        acc = 0.0
        for j in range(k, q + 1):
            th = 1.0 if j == 0 else theta[j - 1]
            acc += th * psi[j - k]
        rhs[k] = sigma2 * acc
    # gamma(k) - sum_i phi_i gamma(|k - i|) = rhs_k for k = 0..p
    mat = np.zeros((p + 1, p + 1))
    for k in range(p + 1):
        mat[k, k] += 1.0
        for i in range(1, p + 1):
            mat[k, abs(k - i)] -= phi[i - 1]
    gamma = np.zeros(rhs_len)
    gamma[: p + 1] = _solve_pivoted(mat, rhs[: p + 1].copy())
    for k in range(p + 1, rhs_len):
        acc = rhs[k]
        for i in range(1, p + 1):
            acc += phi[i - 1] * gamma[k - i]
        gamma[k] = acc
    return gamma[:n_lags].copy()


@njit(cache=True)
def _solve_pivoted(mat, rhs):
    """mat^-1 rhs by Gaussian elimination with partial pivoting, overwriting both: for the
    21 x 21 system of ARIMA(20, d, 1) it takes half the time of np.linalg.solve, whose
    LAPACK call from numba copies and checks (measured). ``mat`` nonsingular (a stationary
    AR part: its autocovariances are unique)."""
    n = mat.shape[0]
    for col in range(n):
        pivot = col
        for r in range(col + 1, n):
            if abs(mat[r, col]) > abs(mat[pivot, col]):
                pivot = r
        if pivot != col:
            for c in range(col, n):
                mat[col, c], mat[pivot, c] = mat[pivot, c], mat[col, c]
            rhs[col], rhs[pivot] = rhs[pivot], rhs[col]
        inv = 1.0 / mat[col, col]
        for r in range(col + 1, n):
            f = mat[r, col] * inv
            if f != 0.0:
                for c in range(col + 1, n):
                    mat[r, c] -= f * mat[col, c]
                rhs[r] -= f * rhs[col]
    for r in range(n - 1, -1, -1):
        acc = rhs[r]
        for c in range(r + 1, n):
            acc -= mat[r, c] * rhs[c]
        rhs[r] = acc / mat[r, r]
    return rhs


@njit(cache=True)
def initial_prior(xz, start, phi, theta, sigma2, d):
    """Mean and covariance of (x_{T-d-j}, j < p; eps_{T-j}, j < q) given x_{start..T},
    T = start + d - 1 (size p + q)."""
    p = phi.shape[0]
    q = theta.shape[0]
    nz = p + q
    gamma = arma_autocovariance(phi, theta, sigma2, max(p, 1))
    psi = psi_weights(phi, theta, max(p, q) + 1)
    cov_z = np.zeros((nz, nz))  # z = (u_T..u_{T-p+1}, eps_T..eps_{T-q+1}), u = Delta^d x
    for i in range(p):
        for j in range(p):
            cov_z[i, j] = gamma[abs(i - j)]
        for j in range(i, q):  # cov(u_{T-i}, eps_{T-j}) = sigma2 psi_{j-i}
            cov_z[i, p + j] = sigma2 * psi[j - i]
            cov_z[p + j, i] = cov_z[i, p + j]
    for j in range(q):
        cov_z[p + j, p + j] = sigma2
    mean = np.zeros(nz)
    mean[:p] = _known_levels(xz, start + d - 1, d, p)[d:]
    return mean, _integrated(cov_z, p, d)


@njit(cache=True)
def _known_levels(xz, big_t, d, p):
    """x_T, x_{T-1}, ..., x_{T-d-p+1} (T = ``big_t``) as far as the last d levels
    x_{T-d+1..T} give them: x_{T-j-d} = (u_{T-j} - sum_{k<d} binom_k x_{T-j-k}) / binom_d,
    binom_k = (-1)^k C(d, k), with u = Delta^d x left out (its part is the covariance's,
    :func:`_integrated`)."""
    levels = np.zeros(d + p)
    for k in range(d):
        levels[k] = xz[big_t - k]
    binom = np.zeros(d + 1)
    binom[0] = 1.0
    for k in range(1, d + 1):
        binom[k] = -binom[k - 1] * (d - k + 1) / k
    for j in range(p):
        acc = 0.0
        for k in range(d):
            acc -= binom[k] * levels[j + k]
        levels[j + d] = acc / binom[d]
    return levels


@njit(cache=True)
def _integrated(cov_z, p, d):
    """B cov_z B' for z = (u_T..u_{T-p+1}, eps...) and B the map from z to
    (x_{T-d}..x_{T-d-p+1}, eps...) given the last d levels: on the u part B is
    (-1)^d L^d with L the lower triangle of ones (x_{T-1-j} = x_T - sum_{i<=j} u_{T-i}
    for d = 1, and d such sums), the identity on the innovations. Each L is a running
    sum down the rows and along the columns: O(p^2) per d where a product of two dense
    (p+q)-square matrices is O((p+q)^3) (tests/separation/test_imputation.py compares
    with those products). The sign (-1)^d cancels on the u block (B_u cov B_u') and stays
    on the blocks between u and the innovations."""
    out = cov_z.copy()
    nz = out.shape[0]
    for _ in range(d):
        for i in range(1, p):  # L from the left on the u rows
            for c in range(nz):
                out[i, c] += out[i - 1, c]
        for r in range(nz):  # L' from the right on the u columns
            for c in range(1, p):
                out[r, c] += out[r, c - 1]
    if d % 2:
        for i in range(p):
            for c in range(p, nz):
                out[i, c] = -out[i, c]
                out[c, i] = -out[c, i]
    return out
