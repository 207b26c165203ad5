"""The spike-mixture state-space smoother of the default method (separation/smoother.py).

Closed forms: the Kalman-RTS smoother of the integrated random walk is the posterior
mean of a Gaussian prior, computed here by a dense solve; a Gaussian-only segment gives
the plain smoother; an isolated spike gets posterior outlier probability 1 and leaves
the level as it is without it. Properties (hypothesis): time reversal, scale and offset
equivariance, probabilities in [0, 1] and 1 at dropouts.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from railldv.rng import generator
from railldv.separation import smoother

FS_HZ = 100e3


def _dense_posterior(y, obs_var, q):
    """E[level | y] and Var[level | y] with a flat prior on the first state (the diffuse
    limit): the weighted least squares of the observations (l_t - y_t) / sqrt(R_t) and
    the state noise L^-1 (z_t - F z_(t-1)), Q = q [[1/3, 1/2], [1/2, 1]] = L L', solved
    densely over all 2N states; its covariance is the inverse normal matrix."""
    n = y.shape[0]
    f = np.array([[1.0, 1.0], [0.0, 1.0]])
    inv_l = np.linalg.inv(np.linalg.cholesky(q * np.array([[1 / 3, 1 / 2], [1 / 2, 1.0]])))
    rows, rhs = [], []
    for t in range(n):
        if np.isfinite(obs_var[t]):
            row = np.zeros(2 * n)
            row[2 * t] = 1.0 / np.sqrt(obs_var[t])
            rows.append(row)
            rhs.append(y[t] / np.sqrt(obs_var[t]))
        if t > 0:
            block = np.zeros((2, 2 * n))
            block[:, 2 * t:2 * t + 2] = inv_l
            block[:, 2 * t - 2:2 * t] = -inv_l @ f
            rows.extend(block)
            rhs.extend([0.0, 0.0])
    a = np.array(rows)
    normal = a.T @ a
    z = np.linalg.solve(normal, a.T @ np.array(rhs))
    return z[0::2], np.diag(np.linalg.inv(normal))[0::2]


def test_spline_smoother_is_the_gaussian_posterior():
    rng = generator(1, "smoother-dense")
    n = 40
    y = np.sin(np.arange(n) / 5.0) + 0.1 * rng.standard_normal(n)
    obs_var = 0.01 * np.exp(rng.standard_normal(n))
    obs_var[[7, 8, 30]] = np.inf  # missing observations
    mean, var = _dense_posterior(y, obs_var, 1e-3)
    level, level_var = smoother.spline_smoother(y, obs_var, 1e-3)
    np.testing.assert_allclose(level, mean, rtol=0, atol=1e-6)
    np.testing.assert_allclose(level_var, var, rtol=1e-4)


def test_half_power_point():
    """In steady state the smoother is about 1 / (1 + lam (2 sin(w / 2))^4): a sine at
    the cut-off keeps about half its power, one an octave below almost all of it."""
    n = 6000
    lam = smoother.spline_lambda(2500.0, FS_HZ)
    t = np.arange(n) / FS_HZ
    gains = []
    for f in (1250.0, 2500.0, 5000.0):
        x = np.sin(2 * np.pi * f * t)
        level, _ = smoother.spline_smoother(x, np.ones(n), 1.0 / lam)
        mid = slice(1000, n - 1000)
        gains.append(np.dot(level[mid], x[mid]) / np.dot(x[mid], x[mid]))
    expected = [1 / (1 + lam * (2 * np.sin(np.pi * f / FS_HZ)) ** 4)
                for f in (1250.0, 2500.0, 5000.0)]
    np.testing.assert_allclose(gains, expected, atol=0.03)
    assert gains[1] == pytest.approx(0.5, abs=0.03)


def _smooth_signal(n, seed):
    rng = generator(seed, "smoother-signal")
    t = np.arange(n) / FS_HZ
    clean = np.sin(2 * np.pi * 300 * t) + 0.5 * np.sin(2 * np.pi * 700 * t + 1.0)
    return clean, clean + 0.02 * rng.standard_normal(n)


def test_gaussian_segment_gives_the_plain_smoother():
    """No outliers: every posterior outlier probability is small and the level is the
    plain smoother's with the observation variance the EM estimated."""
    clean, y = _smooth_signal(3000, 2)
    lam = smoother.spline_lambda(2500.0, FS_HZ)
    level, prob, share, s0, _ = smoother.robust_smoother(y, clean, lam, 4, 3.0)
    assert prob.max() < 0.1 and share < 0.01
    assert np.sqrt(s0) == pytest.approx(0.02, rel=0.1)
    plain, _ = smoother.spline_smoother(y, np.full(y.shape[0], s0), s0 / lam)
    assert np.max(np.abs(level - plain)) < 0.05 * 0.02


def test_isolated_spike_is_rejected():
    clean, y = _smooth_signal(3000, 3)
    lam = smoother.spline_lambda(2500.0, FS_HZ)
    spiky = y.copy()
    spiky[1500] += 1.0
    spiky[2200:2203] -= 0.8  # a spike three samples wide
    level, prob, *_ = smoother.robust_smoother(spiky, clean, lam, 4, 3.0)
    assert prob[1500] > 1 - 1e-6 and np.all(prob[2200:2203] > 1 - 1e-6)
    assert np.sort(prob)[-5] < 0.5  # and nothing else
    ref, *_ = smoother.robust_smoother(y, clean, lam, 4, 3.0)
    assert np.max(np.abs(level - ref)) < 0.2 * 0.02  # the level does not see them
    x1, kept, ran = smoother.despiked(spiky, clean, lam, 4, 3.0)
    assert ran and not kept[1500] and x1[1500] == level[1500]
    assert np.array_equal(x1[kept], spiky[kept]) and kept.sum() > 2990


def test_dropouts_are_missing_observations():
    clean, y = _smooth_signal(2000, 4)
    y[900:930] = np.nan
    lam = smoother.spline_lambda(2500.0, FS_HZ)
    level, prob, *_ = smoother.robust_smoother(y, clean, lam, 4, 3.0)
    assert np.all(prob[900:930] == 1.0) and np.isfinite(level).all()
    assert np.max(np.abs(level[900:930] - clean[900:930])) < 0.05


def test_constant_residual_scale_zero_does_not_run():
    y = np.full(500, 0.3)
    x1, kept, ran = smoother.despiked(y, y.copy(), 10.0, 4, 3.0)
    assert not ran and not kept.any() and np.array_equal(x1, y)


_SIGNALS = st.tuples(st.integers(0, 2**16), st.integers(200, 800),
                     st.floats(0.0, 0.2), st.floats(0.1, 10.0), st.floats(-2.0, 2.0))


@settings(max_examples=25, deadline=None)
@given(_SIGNALS)
def test_reversal_scale_and_offset(args):
    """The posterior is the same read backwards (the diffuse prior is diffuse at either
    end), and scaling and shifting the segment scales and shifts the level (up to the
    start's finite prior variance, 1e6 against segments scaled to max |x| = 1)."""
    seed, n, spike_share, scale, offset = args
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS_HZ
    clean = np.sin(2 * np.pi * 400 * t + rng.uniform(0, 6))
    y = clean + 0.05 * rng.standard_normal(n)
    hit = rng.random(n) < spike_share
    y[hit] += rng.choice([-2.0, 2.0], hit.sum())
    lam = smoother.spline_lambda(2500.0, FS_HZ)
    level, prob, *_ = smoother.robust_smoother(y, clean, lam, 3, 3.0)
    assert np.all((prob >= 0) & (prob <= 1)) and np.isfinite(level).all()
    back, prob_back, *_ = smoother.robust_smoother(y[::-1].copy(), clean[::-1].copy(), lam, 3,
                                                   3.0)
    np.testing.assert_allclose(back[::-1], level, atol=1e-6)
    np.testing.assert_allclose(prob_back[::-1], prob, atol=1e-6)
    moved, prob_moved, *_ = smoother.robust_smoother(scale * y + offset, scale * clean + offset,
                                                     lam, 3, 3.0)
    np.testing.assert_allclose(moved, scale * level + offset, atol=1e-6 * scale + 1e-6)
    np.testing.assert_allclose(prob_moved, prob, atol=1e-5)


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-3, 0.5), st.floats(1e-6, 1e2), st.floats(9.0, 1e6),
       st.integers(0, 2**32 - 1))
def test_posterior_is_bayes_rule_on_the_two_gaussians(share, s0, ratio, seed):
    """pi_t = p N(r_t; 0, s1 + P_t) / (p N(r_t; 0, s1 + P_t) + (1 - p) N(r_t; 0, s0 + P_t)),
    the densities written out (SciPy), on residuals from inliers to far outliers; NaN
    samples are missing (probability 1)."""
    from scipy.stats import norm

    rng = generator(seed, "posterior")
    n = 64
    s1 = ratio * s0
    var = rng.uniform(0.0, 2.0, n) * s0
    r = rng.standard_normal(n) * np.sqrt(s0) * rng.choice([0.1, 1.0, 3.0, 30.0], n)
    finite = rng.uniform(size=n) > 0.1
    prob = np.empty(n)
    smoother._posterior(r, var, finite, share, s0, s1, prob, np.empty(n))
    out = share * norm.pdf(r, scale=np.sqrt(s1 + var))
    inl = (1 - share) * norm.pdf(r, scale=np.sqrt(s0 + var))
    with np.errstate(invalid="ignore"):
        expected = np.where(finite, out / (out + inl), 1.0)
    both_underflow = finite & (out + inl == 0)  # |r| beyond ~38 sd of both: an outlier
    expected[both_underflow] = 1.0
    np.testing.assert_allclose(prob, expected, rtol=1e-9, atol=1e-300)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-800.0, 0.0), min_size=1, max_size=300),
       st.sampled_from([0.0, -1e-300, -5e-324, -708.0, -708.5, -745.2, -1e300, -np.inf]))
def test_the_vectorised_exp_is_numpys_to_an_ulp(values, special):
    """exp_nonpositive within 1 ulp of np.exp on [-708, 0], 0 below (where np.exp is
    below the normal floats): a wrong Taylor coefficient, a wrong split of ln 2 or an
    exponent field off by one fails it."""
    from railldv.separation._exp import LOWEST, exp_nonpositive

    x = np.array([*values, special])
    out = np.empty_like(x)
    exp_nonpositive(x, out, np.empty_like(x))
    ref = np.exp(x)
    normal = x >= LOWEST
    assert np.all(np.abs(out[normal] - ref[normal]) <= np.spacing(ref[normal]))
    assert np.all(out[~normal] == 0.0) and np.all(ref[~normal] < 3e-308)
    same = x.copy()
    exp_nonpositive(same, same, np.empty_like(x))  # in place
    assert np.array_equal(same, out)
