"""Numba kernels of the ARIMA estimator: lagged products and the AR / inverse-MA filters.

Lagged products ``S[j, l] = sum_{t=t0}^{n-1} x_j[t] v[t - l]`` are summed four lags
at a time and for up to three series ``x_j`` in one pass over the samples: each
loaded ``v[t - l]`` serves several products, so the passes are bound by
arithmetic rather than by loads. Least-squares normal equations are then formed
along diagonals, O(N) per diagonal: sum_t a_{t-l} b_{t-l'} over a fixed row range
changes by two end terms from (l, l') to (l+1, l'+1), so only the first element
of each diagonal (a lagged product) is summed in full.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Re-association lets the sums vectorise; no assumption about NaN/inf.
_FAST = {"reassoc", "contract"}


@njit(cache=True, fastmath=_FAST)
def lag_products(x0, x1, x2, v, t0, lags, n_series):
    """S[j, l] = sum_{t=t0}^{n-1} x_j[t] v[t - l] for l < lags, rows j < 3.

    With ``n_series = 1`` only x0 is read (rows 1-2 are zero); otherwise all three
    are summed (repeat a series to get two). Needs t0 >= lags - 1.
    """
    n = v.shape[0]
    out = np.zeros((3, lags))
    a, b, c = x0[t0:n], x1[t0:n], x2[t0:n]
    m = a.shape[0]
    d = 0
    while d + 4 <= lags:
        w0, w1 = v[t0 - d : n - d], v[t0 - d - 1 : n - d - 1]
        w2, w3 = v[t0 - d - 2 : n - d - 2], v[t0 - d - 3 : n - d - 3]
        if n_series == 1:
            s0 = s1 = s2 = s3 = 0.0
            for i in range(m):
                s0 += a[i] * w0[i]
                s1 += a[i] * w1[i]
                s2 += a[i] * w2[i]
                s3 += a[i] * w3[i]
            out[0, d], out[0, d + 1], out[0, d + 2], out[0, d + 3] = s0, s1, s2, s3
        else:
            _four_lags_three_series(a, b, c, w0, w1, w2, w3, out, d)
        d += 4
    for lag in range(d, lags):
        w = v[t0 - lag : n - lag]
        s0 = s1 = s2 = 0.0
        for i in range(m):
            s0 += a[i] * w[i]
            if n_series > 1:
                s1 += b[i] * w[i]
                s2 += c[i] * w[i]
        out[0, lag], out[1, lag], out[2, lag] = s0, s1, s2
    return out


@njit(cache=True, fastmath=_FAST)
def _four_lags_three_series(a, b, c, w0, w1, w2, w3, out, d):
    """out[:, d:d+4] = the products of a, b, c with the shifted series w0..w3."""
    a0 = a1 = a2 = a3 = b0 = b1 = b2 = b3 = c0 = c1 = c2 = c3 = 0.0
    for i in range(a.shape[0]):
        p, q, r = a[i], b[i], c[i]
        s0, s1, s2, s3 = w0[i], w1[i], w2[i], w3[i]
        a0 += p * s0
        a1 += p * s1
        a2 += p * s2
        a3 += p * s3
        b0 += q * s0
        b1 += q * s1
        b2 += q * s2
        b3 += q * s3
        c0 += r * s0
        c1 += r * s1
        c2 += r * s2
        c3 += r * s3
    out[0, d], out[0, d + 1], out[0, d + 2], out[0, d + 3] = a0, a1, a2, a3
    out[1, d], out[1, d + 1], out[1, d + 2], out[1, d + 3] = b0, b1, b2, b3
    out[2, d], out[2, d + 1], out[2, d + 2], out[2, d + 3] = c0, c1, c2, c3


@njit(cache=True)
def gram_from_heads(a, b, pos, neg, la_max, lb_max, t0, same):
    """G[l, l'] = sum_{t=t0}^{n-1} a_{t-l} b_{t-l'} (0 <= l <= la_max, 0 <= l' <= lb_max)
    from its diagonals' first elements: ``pos[k] = G[0, k]`` and ``neg[k] = G[k, 0]``.

    Two end corrections per step along a diagonal. With ``same`` (a is b) only
    l' >= l is walked and mirrored.
    """
    n = a.shape[0]
    g = np.zeros((la_max + 1, lb_max + 1))
    for delta in range(-la_max, lb_max + 1):
        if same and delta < 0:
            continue
        la = 0 if delta >= 0 else -delta
        lb = la + delta
        acc = pos[delta] if delta >= 0 else neg[-delta]
        while True:
            g[la, lb] = acc
            if same:
                g[lb, la] = acc
            if la == la_max or lb == lb_max:
                break
            acc += a[t0 - 1 - la] * b[t0 - 1 - lb] - a[n - 1 - la] * b[n - 1 - lb]
            la += 1
            lb += 1
    return g


@njit(cache=True)
def lag_gram(a, b, la_max, lb_max, t0, same):
    """G[l, l'] = sum_{t=t0}^{n-1} a_{t-l} b_{t-l'} for 0 <= l <= la_max, 0 <= l' <= lb_max
    (``same``: a is b). Needs t0 >= max(la_max, lb_max)."""
    pos = lag_products(a, a, a, b, t0, lb_max + 1, 1)[0]
    neg = pos if same else lag_products(b, b, b, a, t0, la_max + 1, 1)[0]
    return gram_from_heads(a, b, pos, neg, la_max, lb_max, t0, same)


@njit(cache=True, fastmath={"contract"})
def ar_residuals(u, a, start):
    """e_t = u_t - sum_k a_k u_{t-k} for t >= start (0 before).

    Eight lags per pass over the samples (one load and store of e_t per eight
    products); the lags are subtracted in order, as in a plain loop.
    """
    n = u.shape[0]
    e = np.zeros(n)
    if start >= n:
        return e
    e[start:] = u[start:]
    dst = e[start:]
    k0 = 0
    while k0 + 8 <= a.shape[0]:
        c0, c1, c2, c3 = a[k0], a[k0 + 1], a[k0 + 2], a[k0 + 3]
        c4, c5, c6, c7 = a[k0 + 4], a[k0 + 5], a[k0 + 6], a[k0 + 7]
        lo = start - k0  # views from u_{start-k-1}; the first len(dst) samples are read
        w0, w1, w2, w3 = u[lo - 1 :], u[lo - 2 :], u[lo - 3 :], u[lo - 4 :]
        w4, w5, w6, w7 = u[lo - 5 :], u[lo - 6 :], u[lo - 7 :], u[lo - 8 :]
        for i in range(dst.shape[0]):
            acc = dst[i] - c0 * w0[i]
            acc -= c1 * w1[i]
            acc -= c2 * w2[i]
            acc -= c3 * w3[i]
            acc -= c4 * w4[i]
            acc -= c5 * w5[i]
            acc -= c6 * w6[i]
            acc -= c7 * w7[i]
            dst[i] = acc
        k0 += 8
    for k in range(k0, a.shape[0]):
        coef = a[k]
        src = u[start - k - 1 : n - k - 1]
        for i in range(dst.shape[0]):
            dst[i] -= coef * src[i]
    return e


@njit(cache=True, fastmath={"contract"})
def ar_part(x, a):
    """y_t = sum_{i=1}^{p} a_i x_{t-i} (terms with t - i < 0 left out).

    Eight lags per pass over the samples; each y_t adds its lags in order, as in
    a plain loop over the lags.
    """
    n = x.shape[0]
    y = np.zeros(n)
    k0 = 0  # lags k0 + 1 .. k0 + 8 in this pass
    while k0 + 8 <= a.shape[0]:
        for t in range(k0 + 1, min(k0 + 8, n)):  # head: only lags up to t exist
            acc = y[t]
            for i in range(k0 + 1, t + 1):
                acc += a[i - 1] * x[t - i]
            y[t] = acc
        c0, c1, c2, c3 = a[k0], a[k0 + 1], a[k0 + 2], a[k0 + 3]
        c4, c5, c6, c7 = a[k0 + 4], a[k0 + 5], a[k0 + 6], a[k0 + 7]
        start = k0 + 8  # from here all eight lags exist; views from x_{start-i}
        dst = y[start:]
        w0, w1, w2, w3 = x[7:], x[6:], x[5:], x[4:]
        w4, w5, w6, w7 = x[3:], x[2:], x[1:], x[0:]
        for j in range(dst.shape[0]):
            acc = dst[j] + c0 * w0[j]
            acc += c1 * w1[j]
            acc += c2 * w2[j]
            acc += c3 * w3[j]
            acc += c4 * w4[j]
            acc += c5 * w5[j]
            acc += c6 * w6[j]
            acc += c7 * w7[j]
            dst[j] = acc
        k0 += 8
    for i in range(k0 + 1, a.shape[0] + 1):
        if i >= n:
            break
        coef = a[i - 1]
        src = x[: n - i]
        dst = y[i:]
        for j in range(dst.shape[0]):
            dst[j] += coef * src[j]
    return y


@njit(cache=True)
def inverse_ma_filter(s, theta):
    """y with theta(B) y = s, i.e. y_t = s_t - sum_j theta_j y_{t-j} (zero start)."""
    n = s.shape[0]
    q = theta.shape[0]
    y = np.empty(n)
    if q == 1 and n > 0:
        # The recursion is latency-bound: carry y_{t-1} in a register, not through memory.
        th = theta[0]
        prev = s[0]
        y[0] = prev
        for t in range(1, n):
            prev = s[t] - th * prev
            y[t] = prev
        return y
    for t in range(n):
        acc = s[t]
        for j in range(1, min(q, t) + 1):
            acc -= theta[j - 1] * y[t - j]
        y[t] = acc
    return y
