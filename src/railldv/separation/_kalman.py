"""Numba kernel: exact one-step ARIMA predictions of a series with missing samples.

The filter is the Kalman filter of the ARIMA(p, d, q) model written for the
levels, x_t = sum_i a_i x_{t-i} + eps_t + sum_j theta_j eps_{t-j} with
a(B) = phi(B) (1 - B)^d, and with no measurement noise. Its Markov state is
the window of the last r = p + d levels and the last q innovations. Observed
levels in the window are known exactly, so the only uncertain quantities are
the *missing* levels still inside the window and the q innovations: the filter
keeps the Gaussian mean and covariance of just those (the "unknown set", of
size m = missing-in-window + q, stored densely), which costs O(r + m^2) per
sample instead of the O(r^2) of a dense state covariance. An unknown leaving
the window is marginalised out (its row and column are deleted). A labelled
sample is a missing observation; its replacement is the one-step prediction
E[x_t | observed x_<t]; it enters the state with its full predictive
variance, so later observations correct it instead of compounding its error.

Start: the integrated part is diffuse, as in statsmodels' exact diffuse
initialisation. The filter starts at the first run of d observed samples;
before it (d > 0) this direction has no information (``informed = False``).
At the start the earlier levels and innovations get their stationary prior
given those d levels, from the ARMA autocovariances
(:mod:`~railldv.separation._arma_prior`). With the first d samples observed the
predictions equal statsmodels' for the same parameters.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from railldv.separation._arma_prior import initial_prior
from railldv.separation._lagged import ar_part

# Re-association lets the inner products vectorise; no assumption about NaN/inf.
_FAST = {"reassoc", "contract"}
# error_model="numpy" below: no zero-division checks in the filter loop (the
# divisors, v = c'Pc + sigma2 and the ring sizes r, q, are never zero there).


@njit(cache=True)
def level_coefficients(phi, d):
    """a_1..a_r of a(B) = phi(B) (1 - B)^d, the AR polynomial of the levels."""
    p = phi.shape[0]
    poly = np.zeros(p + d + 1)  # 1 - sum a_i B^i, as coefficients of B^i
    poly[0] = 1.0
    for i in range(p):
        poly[i + 1] = -phi[i]
    for _ in range(d):
        for i in range(p + d, 0, -1):
            poly[i] -= poly[i - 1]
    return -poly[1:]


@njit(cache=True)
def find_start(observed, d):
    """First index s with observed[s..s+d-1] all True (0 for d = 0); -1 if none."""
    if d == 0:
        return 0
    run = 0
    for t in range(observed.shape[0]):
        if observed[t]:
            run += 1
            if run == d:
                return t - d + 1
        else:
            run = 0
    return -1


@njit(cache=True, error_model="numpy")
def _delete(k, m, mu, cov, var_time, var_kind, lag_idx, eps_idx, r, q, now):
    """Remove unknown k (marginalise) by moving the last one into its place; returns m - 1.

    The moved unknown's ring entry is updated unless it is new at time ``now``
    (registered by the caller afterwards)."""
    last = m - 1
    if k != last:
        mu[k] = mu[last]
        for i in range(last):
            cov[k, i] = cov[last, i]
            cov[i, k] = cov[i, last]
        cov[k, k] = cov[last, last]
        var_time[k] = var_time[last]
        var_kind[k] = var_kind[last]
        if var_time[k] != now:
            if var_kind[k] == 0:
                lag_idx[var_time[k] % r] = k
            else:
                eps_idx[var_time[k] % q] = k
    return last


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def predict_one_step(x, observed, phi, theta, sigma2, d, pred, informed):
    """One-step predictions E[x_t | observed x_<t] of an ARIMA(p, d, q) series.

    Parameters
    ----------
    x : float64[n]
        The series (values where ``observed`` is False are ignored). For d = 0
        it must already be demeaned.
    observed : bool[n]
    phi, theta : float64[p], float64[q]
        AR coefficients of the differenced series (stationary) and MA coefficients.
    sigma2 : float
        Innovation variance (> 0). The predictions do not depend on it.
    d : int
        Differencing order.
    pred, informed : float64[n], bool[n]
        Outputs: the prediction at every t, and whether this direction had any
        information at t (False before the first run of d observed samples).
    """
    n = x.shape[0]
    p = phi.shape[0]
    q = theta.shape[0]
    r = p + d
    a = level_coefficients(phi, d)
    informed[:] = False
    pred[:] = 0.0
    start = find_start(observed, d)
    if start < 0:
        return
    big_t = start + d - 1
    # Known levels, zero where unknown (missing, or before the start).
    xz = np.zeros(n)
    xv, ov, zv = x[start:], observed[start:], xz[start:]  # views indexed from 0: no
    for j in range(zv.shape[0]):  # negative-index checks, so the loop vectorises
        zv[j] = xv[j] if ov[j] else 0.0
    # The known part sum_i a_i x_{t-i} over observed lags does not depend on the
    # filter state: one convolution.
    known_part = ar_part(xz, a)
    max_m = r + q + 2
    mu = np.zeros(max_m)
    cov = np.zeros((max_m, max_m))
    var_time = np.zeros(max_m, dtype=np.int64)
    var_kind = np.zeros(max_m, dtype=np.int64)  # 0: level, 1: innovation
    lag_idx = -np.ones(max(r, 1), dtype=np.int64)  # ring (time mod r) -> unknown or -1
    eps_idx = -np.ones(max(q, 1), dtype=np.int64)  # ring (time mod q) -> unknown
    c = np.zeros(max_m)
    g = np.zeros(max_m)

    mean0, cov0 = initial_prior(xz, start, phi, theta, sigma2, d)
    m = p + q
    for k in range(m):
        mu[k] = mean0[k]
        for k2 in range(m):
            cov[k, k2] = cov0[k, k2]
    for j in range(p):
        var_time[j] = big_t - d - j
        var_kind[j] = 0
        lag_idx[(big_t - d - j) % r] = j
    for j in range(q):
        var_time[p + j] = big_t - j
        var_kind[p + j] = 1
        eps_idx[(big_t - j) % q] = p + j

    ring_r = (big_t + 1) % r if r > 0 else 0  # (t mod r), (t mod q) kept incrementally
    ring_q = (big_t + 1) % q if q > 0 else 0
    # Indices that numba cannot prove non-negative get a wrap-around check on every
    # access; as unsigned integers (U) they get none. All of these are >= 0.
    U = np.uint64
    for t in range(big_t + 1, n):
        it = U(t)
        known = known_part[it]
        mean_u = 0.0
        for k in range(m):
            lag = t - var_time[k]
            c[k] = a[U(lag - 1)] if var_kind[k] == 0 else theta[U(lag - 1)]
            mean_u += c[k] * mu[k]
        cg = 0.0
        for k in range(m):
            acc = 0.0
            for k2 in range(m):
                acc += cov[k, k2] * c[k2]
            g[k] = acc
            cg += c[k] * acc
        prediction = known + mean_u
        pred[it] = prediction
        informed[it] = True
        v = cg + sigma2
        # x_{t-r} and eps_{t-q} leave the window after this step; the new unknowns
        # (eps_t, and x_t if it is missing) take over their slots.
        old_lev = lag_idx[U(ring_r)] if r > 0 else -1
        old_eps = eps_idx[U(ring_q)] if q > 0 else -1
        new_lev = -1
        new_eps = -1
        if observed[it]:
            e = x[it] - prediction
            for k in range(m):
                gk = g[k] / v
                mu[k] += gk * e
                for k2 in range(m):
                    cov[k, k2] -= gk * g[k2]
            if q > 0:
                # eps_t = x_t - known - c'U given x_t: closed forms of the conditioning.
                ratio = sigma2 / v
                se = old_eps
                us = U(se)
                mu[us] = e * ratio
                for k in range(m):
                    cov[us, k] = -g[k] * ratio
                    cov[k, us] = cov[us, k]
                cov[us, us] = cg * ratio
                var_time[us] = t
                new_eps = se
            if old_lev >= 0:  # nothing takes its slot: marginalise it out
                if new_eps == m - 1:
                    new_eps = old_lev
                m = _delete(old_lev, m, mu, cov, var_time, var_kind, lag_idx, eps_idx, r, q, t)
        else:
            if r > 0:
                if old_lev >= 0:
                    sl = old_lev
                else:
                    sl = m
                    m += 1
                ul = U(sl)
                mu[ul] = prediction
                for k in range(m):
                    cov[ul, k] = g[k]
                    cov[k, ul] = g[k]
                cov[ul, ul] = v
                var_time[ul] = t
                var_kind[ul] = 0
                new_lev = sl
            if q > 0:
                se = old_eps
                us = U(se)
                mu[us] = 0.0
                for k in range(m):
                    cov[us, k] = 0.0
                    cov[k, us] = 0.0
                cov[us, us] = sigma2
                if new_lev >= 0:
                    cov[us, U(new_lev)] = sigma2
                    cov[U(new_lev), us] = sigma2
                var_time[us] = t
                new_eps = se
        if r > 0:
            lag_idx[U(ring_r)] = new_lev
            ring_r += 1
            if ring_r == r:
                ring_r = 0
        if q > 0:
            eps_idx[U(ring_q)] = new_eps
            ring_q += 1
            if ring_q == q:
                ring_q = 0


@njit(cache=True)
def impute_bidirectional(x, labelled, phi_f, theta_f, sigma2_f, phi_b, theta_b, sigma2_b, d,
                         mean, x1):
    """Step 2 replacement: x1 = x at unlabelled samples; at labelled ones the mean of the
    forward one-step predictions (model f) and of the backward ones (model b, run on the
    reversed series), one alone where the other direction had no information. ``mean``
    is removed before and restored after (d = 0).

    Returns the number of labelled samples that neither direction could predict
    (x1 is NaN there).
    """
    n = x.shape[0]
    observed = np.empty(n, dtype=np.bool_)
    xs = np.empty(n)
    for t in range(n):
        observed[t] = not labelled[t]
        xs[t] = x[t] - mean if observed[t] else 0.0
    fwd = np.empty(n)
    fwd_ok = np.empty(n, dtype=np.bool_)
    predict_one_step(xs, observed, phi_f, theta_f, sigma2_f, d, fwd, fwd_ok)
    xs_rev = xs[::-1].copy()
    obs_rev = observed[::-1].copy()
    bwd = np.empty(n)
    bwd_ok = np.empty(n, dtype=np.bool_)
    predict_one_step(xs_rev, obs_rev, phi_b, theta_b, sigma2_b, d, bwd, bwd_ok)
    n_lost = 0
    for t in range(n):
        if observed[t]:
            x1[t] = x[t]
            continue
        tb = n - 1 - t
        if fwd_ok[t] and bwd_ok[tb]:
            x1[t] = 0.5 * (fwd[t] + bwd[tb]) + mean
        elif fwd_ok[t]:
            x1[t] = fwd[t] + mean
        elif bwd_ok[tb]:
            x1[t] = bwd[tb] + mean
        else:
            x1[t] = np.nan
            n_lost += 1
    return n_lost
