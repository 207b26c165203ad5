"""Numba kernels: fast ARIMA(p, d, q) estimation (Hannan-Rissanen with a Gauss-Newton step).

On u = Delta^d x (the mean removed when d = 0):

1. Long autoregression AR(L), L = 2 (p + q), by least squares (covariance
   method); its residuals estimate the innovations eps.
2. Least squares of u_t on u_{t-1..t-p} and eps_{t-1..t-q} (Hannan-Rissanen).
   For q = 0 this is the AR(p) least-squares fit and the procedure ends.
3. One Gauss-Newton step on the conditional sum of squares (Hannan & Kavalieris'
   third stage), kept only if it lowers that sum (else halved, twice).

Least-squares normal equations are formed from lagged products along
diagonals (:mod:`railldv.separation._lagged`).

Finally the AR polynomial is made stationary and the MA polynomial
invertible: reciprocal roots outside the unit circle are reflected
(1/conj(root): same spectrum shape; the MA scale goes into sigma^2), then any
of modulus above ``MAX_AR_ROOT`` / ``MAX_MA_ROOT`` is shrunk radially onto
that circle.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from railldv.separation._lagged import (
    ar_residuals,
    gram_from_heads,
    inverse_ma_filter,
    lag_gram,
    lag_products,
)

MAX_AR_ROOT = 0.999
MAX_MA_ROOT = 0.99

STATUS_OK = 0
STATUS_DEGENERATE = 2  # no variation (constant signal): random-walk / mean model
STATUS_CONSTRAINED = 4  # roots were reflected or shrunk
STATUS_NO_REFINEMENT = 8  # the Gauss-Newton step did not lower the sum of squares
#: Floors that keep the model's innovation variance a normal float after scaling back
#: (separate() works on x / max|x|): differences below 1e-140 of the largest sample
#: per sample RMS are treated as no variation, and the innovation variance is at least
#: 1e-20 of the differenced series' (a residual of round-off, or one that underflowed).
_MIN_POWER_PER_SAMPLE = 1e-280
_MIN_RELATIVE_SIGMA2 = 1e-20

_FAST = {"reassoc", "contract"}

def long_ar_order(p: int, q: int) -> int:
    """Order L of the long autoregression of the first stage (0 if q = 0)."""
    return 2 * (p + q) if q > 0 else 0


def minimum_rows(p: int, d: int, q: int) -> int:
    """Shortest series the estimator accepts: d + 3 max(L, p) + q + 1 samples."""
    return d + 3 * max(long_ar_order(p, q), p) + q + 1


@njit(cache=True)
def _solve_spd(mat, rhs):
    """Solve a symmetric positive semi-definite system (Cholesky, with a tiny ridge).

    A hand-written Cholesky: for the 20-40 unknowns here it is several times
    faster than a LAPACK call from numba. A pivot that vanishes (a regressor
    that is a combination of the others) gets its coefficient set to 0.
    """
    n = mat.shape[0]
    x = np.zeros(n)
    if n == 0:
        return x
    trace = 0.0
    for i in range(n):
        trace += mat[i, i]
    load = 1e-12 * trace / n + 1e-300
    low = np.zeros((n, n))
    for j in range(n):
        acc = mat[j, j] + load
        for k in range(j):
            acc -= low[j, k] * low[j, k]
        if acc <= load * 1e-3:
            low[j, j] = 0.0
            continue
        d = np.sqrt(acc)
        low[j, j] = d
        _cholesky_column(mat, low, j, d)
    y = np.zeros(n)
    for i in range(n):
        if low[i, i] == 0.0:
            continue
        acc = rhs[i]
        for k in range(i):
            acc -= low[i, k] * y[k]
        y[i] = acc / low[i, i]
    for i in range(n - 1, -1, -1):
        if low[i, i] == 0.0:
            continue
        acc = y[i]
        for k in range(i + 1, n):
            acc -= low[k, i] * x[k]
        x[i] = acc / low[i, i]
    return x


@njit(cache=True)
def _cholesky_column(mat, low, j, d):
    """low[i, j] = (mat[i, j] - sum_{k<j} low[i, k] low[j, k]) / d for i > j.

    Each sum is a chain of dependent subtractions (their order fixed, so the result is
    that of one row at a time); four rows at once give the CPU four chains to overlap.
    """
    n = mat.shape[0]
    lj = low[j, :j]  # row views indexed from 0: no negative-index checks in the loops
    i = j + 1
    while i + 4 <= n:
        r0, r1, r2, r3 = low[i, :j], low[i + 1, :j], low[i + 2, :j], low[i + 3, :j]
        a0, a1, a2, a3 = mat[i, j], mat[i + 1, j], mat[i + 2, j], mat[i + 3, j]
        for k in range(j):
            c = lj[k]
            a0 -= r0[k] * c
            a1 -= r1[k] * c
            a2 -= r2[k] * c
            a3 -= r3[k] * c
        low[i, j], low[i + 1, j], low[i + 2, j], low[i + 3, j] = a0 / d, a1 / d, a2 / d, a3 / d
        i += 4
    for r in range(i, n):
        row = low[r, :j]
        acc = mat[r, j]
        for k in range(j):
            acc -= row[k] * lj[k]
        low[r, j] = acc / d


@njit(cache=True, fastmath=_FAST)
def _innovations(u, phi, theta):
    """Conditional innovations eps of the ARMA: AR residuals from t = p (zero before),
    then theta(B) eps = residuals (zero start)."""
    return inverse_ma_filter(ar_residuals(u, phi, phi.shape[0]), theta)


@njit(cache=True, fastmath=_FAST)
def _css(u, phi, theta, t0):
    """Conditional sum of squares sum_{t >= t0} eps_t^2 of the ARMA (zero start).

    The AR residuals first (:func:`~railldv.separation._lagged.ar_residuals`, eight lags
    per pass over the samples), then for q = 1 the MA recursion straight into the sum:
    the recursion is latency-bound, and an inner product over the p lags inside it
    (the former form) made each step wait for it (1.6x slower at 720 samples, measured).
    """
    n = u.shape[0]
    ss = 0.0
    if theta.shape[0] != 1:
        eps = _innovations(u, phi, theta)
        for t in range(t0, n):
            ss += eps[t] * eps[t]
        return ss
    r = ar_residuals(u, phi, phi.shape[0])
    th = theta[0]
    prev = 0.0
    for t in range(phi.shape[0], n):
        prev = r[t] - th * prev
        if t >= t0:
            ss += prev * prev
    return ss


@njit(cache=True, fastmath=_FAST)
def _gauss_newton_series(u, phi, theta, t0):
    """The series of a Gauss-Newton step: the conditional innovations eps (zero start),
    v = u / theta(B) and eta = eps / theta(B), and the CSS sum_{t >= t0} eps_t^2
    (computed as :func:`_css` does, so that the step's acceptance test compares like
    with like).

    For q = 1 the three recursions run in one loop, where the CPU overlaps them.
    """
    n = u.shape[0]
    p = phi.shape[0]
    if theta.shape[0] != 1:
        eps = _innovations(u, phi, theta)
        ss = 0.0
        for t in range(t0, n):
            ss += eps[t] * eps[t]
        return eps, inverse_ma_filter(u, theta), inverse_ma_filter(eps, theta), ss
    r = ar_residuals(u, phi, p)
    th = theta[0]
    eps = np.zeros(n)  # zero before p, and so is eta
    eta = np.zeros(n)
    v = np.empty(n)
    v_prev = 0.0  # every recursion starts from 0 (u_0 - theta 0 = u_0 exactly)
    for t in range(min(p, n)):
        v_prev = u[t] - th * v_prev
        v[t] = v_prev
    e_prev = h_prev = ss = 0.0
    for t in range(p, n):
        e_prev = r[t] - th * e_prev
        v_prev = u[t] - th * v_prev
        h_prev = e_prev - th * h_prev
        eps[t], v[t], eta[t] = e_prev, v_prev, h_prev
        if t >= t0:
            ss += e_prev * e_prev
    return eps, v, eta, ss


@njit(cache=True)
def _block_system(g_aa, g_ab, g_bb, rhs_a, rhs_b, p, q):
    """Normal equations of a regression on p lags of a and q lags of b.

    ``g_*`` are lag Gram matrices (lag 0 in row/column 0); the right-hand sides
    are row 0 of the Grams of the regressand with a and with b.
    """
    k = p + q
    mat = np.zeros((k, k))
    rhs = np.zeros(k)
    for i in range(p):
        rhs[i] = rhs_a[i + 1]
        for j in range(p):
            mat[i, j] = g_aa[i + 1, j + 1]
        for j in range(q):
            mat[i, p + j] = g_ab[i + 1, j + 1]
            mat[p + j, i] = g_ab[i + 1, j + 1]
    for i in range(q):
        rhs[p + i] = rhs_b[i + 1]
        for j in range(q):
            mat[p + i, p + j] = g_bb[i + 1, j + 1]
    return mat, rhs


@njit(cache=True)
def _regression(u, e, p, q, t0):
    """LS of u_t on (u_{t-1..t-p}, e_{t-1..t-q}), rows t0..n-1: (coefficients, residual SS)."""
    by_u = lag_products(u, e, e, u, t0, p + 1, 2)  # u_t u_{t-l}, e_t u_{t-l}
    by_e = lag_products(u, e, e, e, t0, q + 1, 2)  # u_t e_{t-l}, e_t e_{t-l}
    g_uu = gram_from_heads(u, u, by_u[0], by_u[0], p, p, t0, True)
    g_ue = gram_from_heads(u, e, by_e[0], by_u[1], p, q, t0, False)
    g_ee = gram_from_heads(e, e, by_e[1], by_e[1], q, q, t0, True)
    mat, rhs = _block_system(g_uu, g_ue, g_ee, g_uu[0], g_ue[0], p, q)
    coef = _solve_spd(mat, rhs)
    ss = g_uu[0, 0]
    for i in range(p + q):
        ss -= coef[i] * rhs[i]
    return coef, ss


@njit(cache=True)
def _gauss_newton(u, phi, theta, t0):
    """One Gauss-Newton step on the CSS from an invertible (phi, theta), with halving."""
    p = phi.shape[0]
    q = theta.shape[0]
    # d eps_t / d phi_i = -v_{t-i}, d eps_t / d theta_j = -eta_{t-j}
    eps, v, eta, ss0 = _gauss_newton_series(u, phi, theta, t0)
    # eps_t(new) ~ eps_t - sum_i v_{t-i} dphi_i - sum_j eta_{t-j} dtheta_j
    by_v = lag_products(v, eta, eps, v, t0, p + 1, 3)  # v_t, eta_t, eps_t times v_{t-l}
    by_h = lag_products(v, eta, eps, eta, t0, q + 1, 3)  # ... times eta_{t-l}
    g_vv = gram_from_heads(v, v, by_v[0], by_v[0], p, p, t0, True)
    g_ve = gram_from_heads(v, eta, by_h[0], by_v[1], p, q, t0, False)
    g_ee = gram_from_heads(eta, eta, by_h[1], by_h[1], q, q, t0, True)
    mat, rhs = _block_system(g_vv, g_ve, g_ee, by_v[2], by_h[2], p, q)
    step = _solve_spd(mat, rhs)
    for _ in range(3):
        new_phi = phi + step[:p]
        neg, _, _ = constrain(-(theta + step[p:]), MAX_MA_ROOT)
        new_theta = -neg
        ss1 = _css(u, new_phi, new_theta, t0)
        if ss1 < ss0 and np.isfinite(ss1):
            return new_phi, new_theta, ss1, True
        step *= 0.5
    return phi.copy(), theta.copy(), ss0, False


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
    for i in range(c.shape[0]):
        if not np.isfinite(c[i]):
            return np.zeros(c.shape[0]), 1.0, True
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
def difference(x, d):
    """Delta^d x, and the mean removed (d = 0) or 0."""
    w = x.copy()
    for _ in range(d):
        w = w[1:] - w[:-1]
    mean = 0.0
    if d == 0 and w.shape[0] > 0:
        mean = w.mean()
        w = w - mean
    return w, mean


@njit(cache=True)
def fit_arima(x, p, d, q):
    """Fit ARIMA(p, d, q) to a complete series x (no NaN).

    Returns (phi, theta, sigma2, mean, status). On a series without variation
    the model is phi = theta = 0, sigma2 = 1: it predicts the last value
    (d >= 1) or the mean (d = 0), exact for a constant signal.
    """
    u, mean = difference(x, d)
    n = u.shape[0]
    power = 0.0
    for t in range(n):
        power += u[t] * u[t]
    if not (power > _MIN_POWER_PER_SAMPLE * n and np.isfinite(power)):
        return np.zeros(p), np.zeros(q), 1.0, mean, STATUS_DEGENERATE
    scale = np.sqrt(power / n)
    u = u / scale  # unit RMS: conditioning of the normal equations
    status = STATUS_OK
    if q == 0:
        t0 = p
        coef, ss = _regression(u, np.zeros(n), p, 0, t0)
        phi = coef.copy()
        theta = np.zeros(0)
    else:
        long_order = 2 * (p + q)  # long_ar_order(p, q)
        g = lag_gram(u, u, long_order, long_order, long_order, True)
        a = _solve_spd(g[1:, 1:].copy(), g[0, 1:].copy())
        e = ar_residuals(u, a, long_order)
        t0 = long_order + q
        coef, ss = _regression(u, e, p, q, t0)
        phi = coef[:p].copy()
        neg, _, _ = constrain(-coef[p:].copy(), MAX_MA_ROOT)
        theta = -neg
        phi, theta, ss, improved = _gauss_newton(u, phi, theta, t0)
        if not improved:
            status |= STATUS_NO_REFINEMENT
    sigma2 = ss / max(n - t0, 1)
    phi, _, changed_ar = constrain(phi, MAX_AR_ROOT)
    neg, factor, changed_ma = constrain(-theta, MAX_MA_ROOT)
    theta = -neg
    sigma2 *= factor
    if changed_ar or changed_ma:
        status |= STATUS_CONSTRAINED
    if not (sigma2 > 0 and np.isfinite(sigma2)):
        sigma2 = 1.0
    # an innovation variance below 1e-20 of the series' (a residual of round-off, or one
    # that underflowed: a 1e-162 detail beside a unit spike) is floored there, so that
    # the Kalman filter's innovation variance c'Pc + sigma2 never becomes 0
    return phi, theta, max(sigma2, _MIN_RELATIVE_SIGMA2) * scale * scale, mean, status
