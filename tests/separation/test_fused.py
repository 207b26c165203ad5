"""The fast paths of the separation against straightforward references.

- ``separate``'s one-call path (``_fused``) against the step-by-step path, bit for bit;
- the default's despiking (the spike-mixture smoother and the median of three) against a
  plain NumPy / SciPy transcription of their docstrings;
- the robust kernels (running median, Hampel identifier, in-place median, the segment
  scan) against SciPy / NumPy on inputs full of ties.
"""

from __future__ import annotations

import dataclasses
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage, signal

import railldv
from railldv.config import SeparationParams
from railldv.rng import generator
from railldv.separation import method, robust
from railldv.separation._inputs import scan_segment
from railldv.separation._selection import median_in_place
from railldv.separation.filters import pad_length
from railldv.separation.spikes import spike_count

sys.path.insert(0, str(Path(__file__).parent))
from _separation_signals import FS_HZ, sleeper_signal

_FIELDS = ("raw", "imputed", "vibration", "large_spikes", "small_spikes", "noise", "labelled")


def _signals():
    """(name, x, params): heavy- and light-tailed noise, odd lengths, other settings."""
    rng = generator(11, "fused-test")
    t = np.arange(1500) / FS_HZ
    vib = 1e-3 * np.sin(2 * np.pi * 300 * t)
    yield "low-720", sum(sleeper_signal(720, 0, "low")), SeparationParams()
    yield "high-721", sum(sleeper_signal(721, 1, "high")), SeparationParams()
    yield "gauss", vib + 0.3e-3 * rng.standard_normal(1500), SeparationParams()  # gate closed
    yield "paper", sum(sleeper_signal(900, 2)), SeparationParams(method="paper")
    yield "band", sum(sleeper_signal(2000, 3)), SeparationParams(f_low_hz=80.0, filter_order=3)
    yield "orders", vib + 0.2e-3 * rng.standard_t(3, 1500), SeparationParams(
        ar_order=6, diff_order=0, ma_order=0, spike_percent=10.0, robust_iterations=3)
    yield "d2", vib + 0.2e-3 * rng.standard_t(2, 1500), SeparationParams(diff_order=2, ma_order=2)
    yield "floor", sum(sleeper_signal(1440, 4)), SeparationParams(robust_floor_subtraction=0.5)
    yield "floor-band", sum(sleeper_signal(2000, 5)), SeparationParams(
        robust_floor_subtraction=1.0, f_low_hz=80.0)
    yield "wiener", sum(sleeper_signal(1440, 6)), SeparationParams(robust_wiener_passes=6)
    yield "wiener-floor-band", sum(sleeper_signal(2000, 7)), SeparationParams(
        robust_wiener_passes=3, robust_floor_subtraction=0.5, f_low_hz=80.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the track model's mode count, reported once
        ldv = railldv.simulate_ldv_signal("vtrack", 2, sleeper=10, seed=0)
    # at 2 km/h the passes reach 3-4 periods of f_H (151, 201 samples); third-order filters
    yield "wiener-201", ldv.signal, SeparationParams(robust_wiener_passes=6, filter_order=3)


@pytest.mark.parametrize("name, x, p", list(_signals()), ids=lambda v: v if isinstance(v, str)
                         else "")
def test_one_call_path_equals_the_stepwise_path_bit_for_bit(name, x, p):
    """The one-call path runs the same kernels in the same order as the step-by-step
    path: every output and both models are equal, bit for bit."""
    scale = float(np.max(np.abs(x)))
    n_labels = spike_count(x.shape[0], p.spike_percent)
    fused = method._separate_fused(x.copy(), FS_HZ, p, scale, n_labels)
    stepwise = method._separate_stepwise(x.copy(), FS_HZ, p, scale)
    for field in _FIELDS:
        assert np.array_equal(getattr(fused, field), getattr(stepwise, field)), field
    for a, b in ((fused.arima_forward, stepwise.arima_forward),
                 (fused.arima_backward, stepwise.arima_backward)):
        assert np.array_equal(a.ar, b.ar) and np.array_equal(a.ma, b.ma)
        assert (a.sigma2, a.mean, a.status, a.scale, a.diff_order) == (
            b.sigma2, b.mean, b.status, b.scale, b.diff_order)
    # and separate() takes the one-call path here (no NaN, numba backend, P > 0)
    assert np.array_equal(method.separate(x, FS_HZ, p).vibration, fused.vibration)
    # its results are read-only, as the step-by-step path's
    for arr in [getattr(fused, f) for f in _FIELDS] + [fused.arima_forward.ar,
                                                       fused.arima_backward.ma]:
        assert not arr.flags.writeable


def test_the_one_call_paths_construction_equals_the_constructors():
    """method._frozen_instance (a frozen dataclass without its __init__) gives what the
    constructor gives, field by field; a missing field is an error, not a missing
    attribute."""
    x = sum(sleeper_signal(720, 0, "low"))
    sep = method.separate(x, FS_HZ)
    for obj in (sep, sep.arima_forward):
        values = tuple(getattr(obj, f.name) for f in dataclasses.fields(obj))
        built, constructed = method._frozen_instance(type(obj), values), type(obj)(*values)
        assert type(built) is type(constructed) and vars(built) == vars(constructed)
        with pytest.raises(dataclasses.FrozenInstanceError):
            built.scale = 2.0
        with pytest.raises(ValueError):
            method._frozen_instance(type(obj), values[:-1])


def _reference_refine(x0, x1, fs, f_high, order, threshold, iterations, min_kurtosis):
    """robust.refine written plainly from its module docstring, with SciPy and NumPy."""
    n = x0.shape[0]
    sos = signal.butter(order, f_high, "lowpass", fs=fs, output="sos")

    def low_pass(v):
        return signal.sosfiltfilt(sos, v, padtype="odd", padlen=pad_length(n, f_high, fs))

    finite = np.isfinite(x0)
    window = 2 * max(1, round(fs / (4 * f_high))) + 1
    short = 2 * max(1, round(fs / (20 * f_high))) + 1
    half = max(1, round(fs / (16 * f_high)))
    r = np.where(finite, x0 - low_pass(x1), 0.0)
    if iterations < 1 or not np.max(np.abs(r)) > 1e-12:
        return x1
    rf = r[finite] - r[finite].mean()
    if not np.mean(rf**4) / np.mean(rf**2) ** 2 - 3 > min_kurtosis:
        idx = np.arange(n)
        xf = np.interp(idx, idx[finite], x0[finite])
        rm = ndimage.median_filter(xf, size=short, mode="nearest")
        return np.median([x1, rm, _hampel(xf, half)], axis=0)
    start = low_pass(ndimage.median_filter(x1, size=window, mode="nearest"))
    current = _reference_despiked(x0, start, fs, 1.25 * f_high, iterations, threshold)
    if current is None:
        return x1
    window = _reference_window(low_pass(current), fs, f_high)
    rm = ndimage.median_filter(np.where(finite, x0, current), size=window, mode="nearest")
    return np.where(finite, np.median([current, x1, rm], axis=0), current)


def _reference_smoother(y, obs_var, q):
    """Kalman filter and RTS smoother of the integrated random walk, in 2 x 2 matrices."""
    f = np.array([[1.0, 1.0], [0.0, 1.0]])
    qm = q * np.array([[1 / 3, 1 / 2], [1 / 2, 1.0]])
    h = np.array([1.0, 0.0])
    a, p = np.zeros(2), 1e6 * np.eye(2)
    filt, pred = [], []
    for t in range(y.shape[0]):
        if t > 0:
            a, p = f @ a, f @ p @ f.T + qm
        pred.append(p)
        if np.isfinite(obs_var[t]):
            k = p @ h / (h @ p @ h + obs_var[t])
            a, p = a + k * (y[t] - a[0]), p - np.outer(k, h @ p)
        filt.append((a, p))
    m, ps = filt[-1]
    level, var = [m[0]], [ps[0, 0]]
    for t in range(y.shape[0] - 2, -1, -1):
        af, pf = filt[t]
        g = pf @ f.T @ np.linalg.inv(pred[t + 1])
        m = af + g @ (m - f @ af)
        ps = pf + g @ (ps - pred[t + 1]) @ g.T
        level.append(m[0])
        var.append(ps[0, 0])
    return np.array(level[::-1]), np.array(var[::-1])


def _reference_despiked(y, start, fs, cutoff, passes, threshold):
    """smoother.despiked from its module docstring: EM for the spike mixture's share p
    and variances s0^2, s1^2 (p in [1e-3, 0.5], s1^2 >= 9 s0^2), then y where the
    posterior outlier probability is at most 0.15 and the smoothed level elsewhere."""
    finite = np.isfinite(y)
    lam = 1.0 / (2.0 * np.sin(np.pi * cutoff / fs)) ** 4
    r = np.where(finite, y - start, 0.0)
    s0 = (1.4826 * np.median(np.abs(r[finite]))) ** 2
    if not s0 > 0:
        return None
    big = finite & (r**2 > threshold**2 * s0)
    share = np.clip(big.sum() / finite.sum(), 1e-3, 0.5)
    s1 = max(np.sum(r[big] ** 2) / big.sum() if big.any() else 0.0, 9 * s0)
    var = np.zeros(y.shape[0])

    def posterior():
        v0, v1 = s0 + var, s1 + var
        log_odds = np.log(share / (1 - share)) + 0.5 * (np.log(v0 / v1) + r**2 * (1 / v0 - 1 / v1))
        with np.errstate(over="ignore"):
            return np.where(finite, 1 / (1 + np.exp(-log_odds)), 1.0)

    level = start
    for _ in range(passes):
        prob = posterior()
        obs_var = np.where(finite, 1 / ((1 - prob) / s0 + prob / s1), np.inf)
        level, var = _reference_smoother(np.where(finite, y, 0.0), obs_var, s0 / lam)
        r = np.where(finite, y - level, 0.0)
        e2 = (r**2 + var)[finite]
        w1 = prob[finite]
        share = np.clip(w1.mean(), 1e-3, 0.5)
        s0 = np.sum((1 - w1) * e2) / np.sum(1 - w1)
        s1 = max(np.sum(w1 * e2) / np.sum(w1), 9 * s0)
    return np.where(finite & (posterior() <= 0.15), y, level)


def _reference_window(s, fs, f_high, loss=0.02):
    """The median of three's window, from robust._adapted_window's docstring: the longest
    of 25, 37, 51, 77, 101 samples (half a period of f_H, then 0.7, 1, 1.5, 2 periods),
    growing while the running median of the fit (every 4th sample, windows 4x shorter)
    changes it by less than 2 % of its variance."""
    period = fs / f_high
    windows = [2 * round(period / 4) + 1] + [2 * round(period * m / 2) + 1
                                              for m in (0.7, 1.0, 1.5, 2.0)]
    step = windows[0] // 6
    sd = s[::step]
    chosen = windows[0]
    for k in windows[1:]:
        half = (k // 2 + step // 2) // step
        change = np.sum((ndimage.median_filter(sd, size=2 * half + 1, mode="nearest") - sd) ** 2)
        if not change < loss * np.sum((sd - sd.mean()) ** 2):
            break
        chosen = k
    return chosen


def _hampel(x, h, n_sigmas=3.0):
    from numpy.lib.stride_tricks import sliding_window_view

    windows = sliding_window_view(np.pad(x, h, mode="reflect"), 2 * h + 1)
    med = np.median(windows, axis=1)
    mad = 1.4826 * np.median(np.abs(windows - med[:, None]), axis=1)
    return np.where(np.abs(x - med) > n_sigmas * mad, med, x)


@pytest.mark.parametrize("case", ["heavy", "light", "dropouts"])
def test_refine_equals_a_plain_transcription(case):
    from railldv.separation import arima
    from railldv.separation.spikes import label_spikes

    vib, noise = sleeper_signal(3000, 4, "high")
    x = vib + noise
    if case == "light":
        x = vib + 0.3e-3 * generator(5, "refine-light").standard_normal(3000)
    if case == "dropouts":
        x[1000:1040] = np.nan
    xs = x / np.nanmax(np.abs(x))
    x1 = arima.impute_numba(xs, label_spikes(xs, 25.0), 20, 1, 1)[0]
    got, kept = robust.refine(xs, x1, FS_HZ, 2000.0, 4, 3.0, 8, 6.0)
    assert kept is not None
    expected = _reference_refine(xs, x1, FS_HZ, 2000.0, 4, 3.0, 8, 6.0)
    assert not np.allclose(expected, x1)  # it did refine
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)


_TIES = st.lists(st.integers(-3, 3).map(float) | st.floats(-1e3, 1e3), min_size=1,
                 max_size=80).map(np.array)


@settings(max_examples=300, deadline=None)
@given(_TIES, st.integers(0, 12))
def test_running_median_is_scipys(x, half):
    k = 2 * half + 1
    assert np.array_equal(robust.running_median(x, k),
                          ndimage.median_filter(x, size=k, mode="nearest"))


@settings(max_examples=300, deadline=None)
@given(_TIES, st.integers(1, 6), st.sampled_from([1.0, 3.0]))
def test_hampel_is_the_sliding_window_reference(x, half, n_sigmas):
    if x.shape[0] <= half:  # NumPy's reflection needs more samples than the pad
        x = np.r_[x, x, x, np.arange(half + 1.0)]
    assert np.array_equal(robust.hampel(x, half, n_sigmas), _hampel(x, half, n_sigmas))


@settings(max_examples=300, deadline=None)
@given(_TIES)
def test_median_in_place_is_numpys(x):
    assert median_in_place(x.copy()) == np.median(x)


def test_median_of_many_equal_values_is_exact():
    """Many equal values stall Lomuto partitions; Hoare's finishes the selection."""
    x = np.r_[np.zeros(4000), np.ones(999), 7.0]
    rng = generator(12, "median-ties")
    for _ in range(3):
        rng.shuffle(x)
        assert median_in_place(x.copy()) == np.median(x) == 0.0


def test_scan_segment():
    x = np.array([1.0, np.nan, -3.0, np.inf, 2.0, -np.inf])
    assert scan_segment(x) == (3, 3, 3.0)
    assert scan_segment(np.array([np.nan, np.nan])) == (-1, 0, 0.0)
    assert scan_segment(np.array([-0.5, 0.25])) == (-1, 2, 0.5)
