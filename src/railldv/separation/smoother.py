"""A robust state-space smoother: a spline state under a spike-mixture observation law.

Model (one segment, scaled to max |x0| = 1):

    state z_t = (level l_t, slope g_t),  l_{t+1} = l_t + g_t,  g_{t+1} = g_t + w_t
    (the integrated random walk; its Kalman smoother is the cubic smoothing spline),
    observation  y_t = l_t + v_t,  v_t ~ (1 - p) N(0, s0^2) + p N(0, s1^2),

with Var w_t = s0^2 / lam. The smoother's steady-state frequency response is about
1 / (1 + lam (2 sin(omega / 2))^4), so ``lam`` = 1 / (2 sin(pi f_c / fs))^4 puts its
half-power point at f_c. The outlier law is estimated by EM: given the smoothed
level's mean m_t and variance P_t, each sample's posterior outlier probability
pi_t = p N(e_t; s1^2 + P_t) / (p N(e_t; s1^2 + P_t) + (1 - p) N(e_t; s0^2 + P_t)),
e_t = y_t - m_t; the next pass smooths with the per-sample observation variance
1 / ((1 - pi_t) / s0^2 + pi_t / s1^2) (the mixture's expected precision) and re-estimates
p, s0^2, s1^2 from the posterior weights. A dropout (NaN) is a missing observation.
Masreliez & Martin (1977); Meinhold & Singpurwalla (1989) give the same posterior form.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from railldv.separation._exp import exp_nonpositive
from railldv.separation._selection import MAD_TO_SIGMA, median_in_place

#: Bounds of the outlier share and of the outlier-to-inlier variance ratio: EM on a
#: two-Gaussian mixture otherwise collapses one component (a share of 0, or s1 = s0).
_SHARE_BOUNDS = (1e-3, 0.5)
_MIN_RATIO = 9.0


def spline_lambda(cutoff_hz: float, fs_hz: float) -> float:
    """The smoothing ratio s0^2 / Var w of a half-power point at ``cutoff_hz``."""
    return 1.0 / (2.0 * math.sin(math.pi * cutoff_hz / fs_hz)) ** 4


def spline_smoother(y: np.ndarray, obs_var: np.ndarray, q: float) -> tuple[np.ndarray, np.ndarray]:
    """(smoothed level, its variance) of the integrated random walk with process variance
    ``q`` observed as y_t + N(0, obs_var[t]); obs_var[t] = inf is missing. Kalman filter
    with a diffuse start (variance 1e6 on a segment scaled to max |y| = 1), then the
    Rauch-Tung-Striebel pass (:func:`spline_level`)."""
    y = np.ascontiguousarray(y, dtype=np.float64)
    level, var = np.empty(y.shape[0]), np.empty(y.shape[0])
    spline_level(y, np.ascontiguousarray(obs_var, dtype=np.float64), float(q),
                 np.empty((12, y.shape[0])), level, var)
    return level, var


@njit(cache=True, error_model="numpy")
def spline_level(y, obs_var, q, work, level, var):
    """:func:`spline_smoother` into ``level`` and ``var`` (``work``: scratch of shape
    (12, N)); ``y`` is read only where obs_var < inf. The Rauch-Tung-Striebel gains and
    the covariances they need are formed in the forward pass from the covariances at
    hand, so the backward pass carries only the smoothed mean and the level's variance
    (two short dependency chains)."""
    n = y.shape[0]
    af0, af1, g00, g01, g10, g11 = work[0], work[1], work[2], work[3], work[4], work[5]
    f00, f01, f11, e00, e01, e11 = work[6], work[7], work[8], work[9], work[10], work[11]
    big = 1e6
    a0, a1 = 0.0, 0.0
    p00, p01, p11 = big, 0.0, big
    q3, q2 = q / 3.0, q / 2.0
    for t in range(n):
        if t > 0:  # predict: F = [[1, 1], [0, 1]], Q = q [[1/3, 1/2], [1/2, 1]]
            n00 = p00 + 2.0 * p01 + p11 + q3
            n01 = p01 + p11 + q2
            n11 = p11 + q
            inv = 1.0 / (n00 * n11 - n01 * n01)
            b00, b10 = p00 + p01, p01 + p11  # Pf F'
            g00[t - 1] = (b00 * n11 - p01 * n01) * inv
            g01[t - 1] = (p01 * n00 - b00 * n01) * inv
            g10[t - 1] = (b10 * n11 - p11 * n01) * inv
            g11[t - 1] = (p11 * n00 - b10 * n01) * inv
            e00[t - 1], e01[t - 1], e11[t - 1] = n00, n01, n11
            a0 = a0 + a1
            p00, p01, p11 = n00, n01, n11
        r = obs_var[t]
        if r < np.inf:
            inv_s = 1.0 / (p00 + r)
            k0, k1 = p00 * inv_s, p01 * inv_s
            v = y[t] - a0
            a0 += k0 * v
            a1 += k1 * v
            p11 -= k1 * p01
            p01 -= k1 * p00
            p00 -= k0 * p00
        af0[t], af1[t] = a0, a1
        f00[t], f01[t], f11[t] = p00, p01, p11
    m0, m1 = a0, a1
    s00, s01, s11 = p00, p01, p11
    level[n - 1], var[n - 1] = m0, s00
    for t in range(n - 2, -1, -1):
        a, b, c, d = g00[t], g01[t], g10[t], g11[t]
        d0 = m0 - (af0[t] + af1[t])
        d1 = m1 - af1[t]
        m0 = af0[t] + a * d0 + b * d1
        m1 = af1[t] + c * d0 + d * d1
        # Ps = Pf + G (Ps_next - Pp_next) G'
        h00, h01, h11 = s00 - e00[t], s01 - e01[t], s11 - e11[t]
        u00, u01 = a * h00 + b * h01, a * h01 + b * h11
        u10, u11 = c * h00 + d * h01, c * h01 + d * h11
        s00 = f00[t] + u00 * a + u01 * b
        s01 = f01[t] + u00 * c + u01 * d
        s11 = f11[t] + u10 * c + u11 * d
        level[t], var[t] = m0, s00


@njit(cache=True)
def _mad(r, finite):
    vals = np.empty(r.shape[0])
    m = 0
    for i in range(r.shape[0]):
        if finite[i]:
            vals[m] = abs(r[i])
            m += 1
    return MAD_TO_SIGMA * median_in_place(vals[:m]) if m else 0.0


@njit(cache=True, error_model="numpy")
def robust_smoother(y, start, lam, passes, threshold):
    """(smoothed level, outlier probability per sample, share p, s0^2, s1^2) after
    ``passes`` EM passes from the fit ``start`` (its residual's MAD and the share beyond
    ``threshold`` scaled MADs set the first law). NaN in ``y``: missing, probability 1."""
    n = y.shape[0]
    finite = ~np.isnan(y)
    r = np.zeros(n)
    for i in range(n):
        if finite[i]:
            r[i] = y[i] - start[i]
    s0 = _mad(r, finite) ** 2
    level = start.copy()
    prob = np.zeros(n)
    if not s0 > 0:
        for i in range(n):
            prob[i] = 0.0 if finite[i] else 1.0
        return level, prob, 0.0, s0, s0
    out, big2, n_fin = 0, 0.0, 0
    for i in range(n):
        if finite[i]:
            n_fin += 1
            if r[i] * r[i] > threshold * threshold * s0:
                out += 1
                big2 += r[i] * r[i]
    share = min(max(out / n_fin, _SHARE_BOUNDS[0]), _SHARE_BOUNDS[1])
    s1 = max(big2 / out if out else 0.0, _MIN_RATIO * s0)
    obs_var = np.empty(n)
    var = np.zeros(n)
    scratch = np.empty(n)
    work = np.empty((12, n))
    for _ in range(passes):
        _posterior(r, var, finite, share, s0, s1, prob, scratch)
        for i in range(n):
            obs_var[i] = 1.0 / ((1.0 - prob[i]) / s0 + prob[i] / s1) if finite[i] else np.inf
        spline_level(y, obs_var, s0 / lam, work, level, var)
        for i in range(n):
            r[i] = y[i] - level[i] if finite[i] else 0.0
        share, s0, s1 = _mixture_law(r, var, finite, prob, s0)
    _posterior(r, var, finite, share, s0, s1, prob, scratch)
    return level, prob, share, s0, s1


@njit(cache=True, fastmath={"contract"}, error_model="numpy")
def _posterior(r, var, finite, share, s0, s1, prob, scratch):
    """Posterior outlier probability of each finite sample given its residual ``r`` from
    the smoothed level of variance ``var``, in ``prob`` (1 at NaN); ``scratch`` a float64
    array as long.

    pi = 1 / (1 + o), o the inlier-to-outlier odds ((1 - p) / p) sqrt(v1 / v0)
    exp(-r^2 (1 / v0 - 1 / v1) / 2), v_k = s_k^2 + var: one square root and one
    exponential, where the log-odds form takes a logarithm too (twice the time,
    measured). The exponentials are one vectorised pass
    (:func:`~railldv.separation._exp.exp_nonpositive`; ``prob`` holds them meanwhile):
    v1 > v0, so the exponent is at most 0; below -708 (a sure outlier) it gives 0 and
    pi = 1, the limit."""
    n = r.shape[0]
    for i in range(n):
        v0, v1 = s0 + var[i], s1 + var[i]
        prob[i] = -0.5 * r[i] * r[i] * (1.0 / v0 - 1.0 / v1)
    exp_nonpositive(prob, prob, scratch)
    prior_inlier_odds = (1.0 - share) / share
    for i in range(n):
        v0, v1 = s0 + var[i], s1 + var[i]
        inlier_odds = prior_inlier_odds * math.sqrt(v1 / v0) * prob[i]
        prob[i] = 1.0 / (1.0 + inlier_odds) if finite[i] else 1.0


@njit(cache=True, error_model="numpy")
def _mixture_law(r, var, finite, prob, s0_old):
    """M step: (share, s0^2, s1^2) from the posterior weights, within the bounds."""
    w0 = w1 = a0 = a1 = 0.0
    for i in range(r.shape[0]):
        if finite[i]:
            e2 = r[i] * r[i] + var[i]
            w1 += prob[i]
            w0 += 1.0 - prob[i]
            a1 += prob[i] * e2
            a0 += (1.0 - prob[i]) * e2
    share = min(max(w1 / (w0 + w1), _SHARE_BOUNDS[0]), _SHARE_BOUNDS[1])
    s0 = a0 / w0 if w0 > 0 else s0_old
    s1 = max(a1 / w1 if w1 > 0 else 0.0, _MIN_RATIO * s0)
    return share, s0, s1


#: The smoother's half-power point in units of f_H: above the band, so that Step 3's
#: low-pass, not the spline, sets the band edge (chosen on the tuning seeds over
#: 0.625-1.5 f_H: lower loses the +5 dB and 20 km/h cells, higher the 2 km/h ones).
CUTOFF_RATIO = 1.25
#: A sample is replaced when its posterior outlier probability exceeds this (chosen on
#: the tuning seeds over 0.1-0.7; 0.1-0.2 a plateau).
OUTLIER_PROBABILITY = 0.15


@njit(cache=True)
def despiked(y, start, lam, passes, threshold):
    """(x1, kept, ran): ``y`` where :func:`robust_smoother`'s posterior outlier
    probability is at most :data:`OUTLIER_PROBABILITY`, the smoothed level elsewhere (and
    at NaN). ``ran`` is False (x1 = ``start``) when the first residual's scale is 0."""
    level, prob, _, s0, _ = robust_smoother(y, start, lam, passes, threshold)
    n = y.shape[0]
    kept = np.zeros(n, np.bool_)
    if not s0 > 0:
        return level, kept, False
    out = level.copy()
    for i in range(n):
        if not math.isnan(y[i]) and prob[i] <= OUTLIER_PROBABILITY:
            kept[i] = True
            out[i] = y[i]
    return out, kept, True
