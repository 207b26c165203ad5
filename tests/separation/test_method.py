"""separate() and separate_batch(): separation quality on a sleeper-like signal, component
identities, batches, parameters, and bad input."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import railldv
from railldv.config import SeparationParams, load_config
from railldv.errors import InputSignalError, InvalidParameterError
from railldv.metrics import pearson_correlation
from railldv.separation import baselines, minimum_length
from railldv.separation.filters import zero_phase
from railldv.separation.spikes import spike_count

sys.path.insert(0, str(Path(__file__).parent))
from _invariants import assert_separation_invariants, floor_subtracted
from _separation_signals import FS_HZ, sleeper_signal

PAPER = SeparationParams(method="paper")

SEEDS = range(4)


def _scores(result, vib, noise):
    return (pearson_correlation(result.vibration, vib), pearson_correlation(result.noise, noise))


@pytest.mark.parametrize("n", [720, 7200])
def test_separates_a_sleeper_signal_as_well_as_the_paper_at_2_kmh(n):
    """Table 1 at 2 km/h: 0.882 (vibration) and 0.943 (noise). Mean over four segments."""
    scores = []
    for seed in SEEDS:
        vib, noise = sleeper_signal(n, seed, "low")
        scores.append(_scores(railldv.separate(vib + noise, FS_HZ), vib, noise))
    vib_corr, noise_corr = np.mean(scores, axis=0)
    assert vib_corr >= 0.882 and noise_corr >= 0.943, (vib_corr, noise_corr)


@pytest.mark.parametrize("regime", ["low", "high"])
@pytest.mark.parametrize("n", [720, 7200])
def test_beats_direct_filtering_where_spikes_dominate(regime, n):
    for seed in SEEDS:
        vib, noise = sleeper_signal(n, seed, regime)
        ours = _scores(railldv.separate(vib + noise, FS_HZ), vib, noise)
        plain = _scores(baselines.direct(vib + noise, FS_HZ), vib, noise)
        assert ours[0] > plain[0] + 0.02 and ours[1] > plain[1], (seed, ours, plain)


def test_components_add_up():
    """x0 = x1 + xi1 exactly; with f_L = 0, x0 = x2 + xi up to the filters' end effects:
    measured max 4e-4 RMS(x0) at the ends, 4e-7 beyond the 150-sample padding."""
    for n, method in ((720, "paper"), (7200, "paper"), (720, "robust"), (7200, "robust")):
        vib, noise = sleeper_signal(n, 1, "low")
        x = vib + noise
        sep = railldv.separate(x, FS_HZ, {"method": method})
        rms = np.sqrt(np.mean(x**2))
        assert np.allclose(sep.imputed + sep.large_spikes, x, rtol=0, atol=1e-15 * rms)
        assert np.allclose(sep.noise, sep.large_spikes + sep.small_spikes, rtol=0, atol=1e-18)
        assert np.max(np.abs(sep.residual)) < 1e-3 * rms
        assert np.max(np.abs(sep.residual[150:-150])) < 1e-5 * rms
        assert np.array_equal(sep.imputed[~sep.labelled], x[~sep.labelled])
        if method == "paper":
            assert sep.labelled.sum() == spike_count(n, 25)


def test_band_pass_residual_is_the_band_below_f_low():
    """x0 - x2 - xi is LP_fL of what Step 3 low-passed: x1 after the floor subtraction
    (the Wiener filter off here; tests/separation/test_wiener.py checks its accounting)."""
    vib, noise = sleeper_signal(7200, 2, "low")
    params = load_config("vtrack-lab").separation.model_copy(  # f_L = 50, f_H = 1500 Hz
        update={"robust_wiener_passes": 0})
    sep = railldv.separate(vib + noise, FS_HZ, params)
    shrunk = floor_subtracted(np.asarray(sep.imputed), FS_HZ, 50.0, 1500.0,
                              params.robust_floor_subtraction)
    below = zero_phase(zero_phase(shrunk, 1500.0, FS_HZ, 4, "lowpass"), 50.0, FS_HZ, 4,
                       "lowpass")
    assert np.max(np.abs(sep.residual - below)) < 1e-3 * np.std(vib + noise)


_ARRAYS = ("raw", "imputed", "vibration", "large_spikes", "small_spikes", "noise", "labelled")


def _assert_identical(a, b):
    """Every array of two Separations equal bit for bit (NaN where NaN), and their settings."""
    for name in _ARRAYS:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert a.params == b.params and a.fs_hz == b.fs_hz
    for fa, fb in ((a.arima_forward, b.arima_forward), (a.arima_backward, b.arima_backward)):
        assert np.array_equal(fa.ar, fb.ar) and np.array_equal(fa.ma, fb.ma)
        assert (fa.diff_order, fa.sigma2, fa.mean, fa.status, fa.scale) == (
            fb.diff_order, fb.sigma2, fb.mean, fb.status, fb.scale)


def test_batch_equals_separate_on_each_segment():
    segs = [np.sum(sleeper_signal(n, 3, "low"), axis=0) for n in (720, 900, 7200)]
    segs[1][[10, 11, 400]] = np.nan  # dropouts too
    batch = railldv.separate_batch(segs, FS_HZ)
    assert isinstance(batch, list) and len(batch) == 3
    for seg, res in zip(segs, batch, strict=True):
        _assert_identical(res, railldv.separate(seg, FS_HZ))
    rows = np.stack([segs[0], segs[0][::-1]])
    as_rows = railldv.separate_batch(rows, FS_HZ, {"spike_percent": 10})
    assert len(as_rows) == 2
    _assert_identical(as_rows[1], railldv.separate(segs[0][::-1], FS_HZ, {"spike_percent": 10}))
    assert len(railldv.separate_batch((segs[0],), FS_HZ)) == 1  # a tuple of one segment


@settings(max_examples=10, deadline=None)
@given(st.integers(1, 4), st.integers(200, 900), st.integers(0, 2**32 - 1))
def test_batch_of_copies_gives_identical_results(k, n, seed):
    x = np.random.default_rng(seed).standard_normal(n) * 1e-3
    results = railldv.separate_batch([x] * k, FS_HZ)
    assert len(results) == k
    for res in results:
        _assert_identical(res, results[0])
    _assert_identical(results[0], railldv.separate(x, FS_HZ))


@pytest.mark.parametrize("batch", [np.zeros((2, 300)), np.zeros((1, 300)),
                                   [np.zeros(300), np.zeros(400)], [np.zeros(300)]])
def test_separate_takes_one_segment_and_points_to_separate_batch(batch):
    with pytest.raises(InputSignalError, match="separate_batch"):
        railldv.separate(batch, FS_HZ)
    with pytest.raises(InputSignalError, match="once per segment"):
        baselines.direct(batch, FS_HZ)


@pytest.mark.parametrize(("bad", "match"), [
    (np.zeros(300), "use separate for one segment"), ([0.0] * 300, "use separate"),
    ([], "empty batch"), (np.zeros((0, 300)), "empty batch"), (np.zeros((2, 2, 300)), "shape"),
    ([np.zeros(300), np.zeros((2, 2))], "list of 1-D arrays"),
    ([np.zeros(300), np.zeros(100)], "segment 1 has 100 samples"),
    ([np.zeros(300), np.r_[np.zeros(200), np.inf]], "segment 1 has an infinite value"),
])
def test_bad_batches(bad, match):
    with pytest.raises(InputSignalError, match=match):
        railldv.separate_batch(bad, FS_HZ)


def test_parameters_from_none_config_dict():
    x = np.sum(sleeper_signal(720, 4, "low"), axis=0)
    default = railldv.separate(x, FS_HZ)
    assert default.params == SeparationParams()
    config = load_config("vtrack")
    assert np.array_equal(railldv.separate(x, FS_HZ, config).vibration, default.vibration)
    other = railldv.separate(x, FS_HZ, {"spike_percent": 10, "ar_order": 5, "method": "paper"})
    assert other.labelled.sum() == 72 and other.arima_forward.order == (5, 1, 1)
    with pytest.raises(InvalidParameterError, match="spike_percent"):
        railldv.separate(x, FS_HZ, {"spike_percent": 150})
    with pytest.raises(InvalidParameterError, match=r"unknown_key|extra"):
        railldv.separate(x, FS_HZ, {"unknown_key": 1})
    with pytest.raises(InvalidParameterError):
        railldv.separate(x, FS_HZ, params="vtrack")


def test_statsmodels_backend_matches_ours():
    x = np.sum(sleeper_signal(400, 5, "low"), axis=0)
    params = {"ar_order": 3, "arima_backend": "statsmodels"}
    exact = railldv.separate(x, FS_HZ, params)
    fast = railldv.separate(x, FS_HZ, {"ar_order": 3})
    size = np.sqrt(np.mean(exact.large_spikes[exact.labelled] ** 2))
    assert np.sqrt(np.mean((exact.imputed - fast.imputed) ** 2)) < 0.05 * size


def test_missing_statsmodels_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "statsmodels.tsa.arima.model", None)
    x = np.sum(sleeper_signal(400, 5, "low"), axis=0)
    with pytest.raises(InvalidParameterError, match="pip install"):
        railldv.separate(x, FS_HZ, {"arima_backend": "statsmodels"})


def test_minimum_length_is_documented_and_enforced():
    assert minimum_length() == 129
    x = np.random.default_rng(0).standard_normal(129)
    assert len(railldv.separate(x, FS_HZ)) == 129
    with pytest.raises(InputSignalError, match="at least 129"):
        railldv.separate(x[:128], FS_HZ)
    assert minimum_length(SeparationParams(ar_order=2, ma_order=0)) == 8


@pytest.mark.parametrize(
    ("bad", "match"),
    [(np.array([]), "empty"), (np.zeros((2, 2, 200)), "1-D"), ([], "empty"),
     (np.zeros(300, dtype=complex), "real"), (["a"] * 300, "real"),
     (np.zeros((0, 300)), "separate_batch"), ([np.zeros(300), np.zeros((2, 2))], "separate_batch")],
)
def test_bad_shapes_and_types(bad, match):
    with pytest.raises(InputSignalError, match=match):
        railldv.separate(bad, FS_HZ)


def test_bad_rates_and_bands():
    x = np.random.default_rng(1).standard_normal(300)
    for fs in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(InvalidParameterError, match="fs_hz"):
            railldv.separate(x, fs)
    with pytest.raises(InvalidParameterError, match="Nyquist"):
        railldv.separate(x, 4000.0)  # f_H = 2000 Hz is the Nyquist frequency
    with pytest.raises(InvalidParameterError, match="f_low_hz"):
        railldv.separate(x, FS_HZ, {"f_low_hz": 2000.0})


def test_infinite_values_are_rejected():
    x = np.random.default_rng(2).standard_normal(300)
    x[17] = np.inf
    with pytest.raises(InputSignalError, match=r"sample 17.*NaN"):
        railldv.separate(x, FS_HZ)


def test_nan_dropouts_are_imputed():
    vib, noise = sleeper_signal(720, 6, "low")
    x = vib + noise
    x[[0, 5, 300, 301, 302, 719]] = np.nan
    nan = np.isnan(x)
    for params in (PAPER, SeparationParams()):
        sep = railldv.separate(x, FS_HZ, params)
        assert sep.labelled[nan].all()
        assert params.method != "paper" or sep.labelled.sum() == 180
        assert np.isfinite(sep.imputed).all() and np.isfinite(sep.vibration).all()
        assert np.array_equal(np.isnan(sep.noise), nan)
        assert np.array_equal(np.isnan(sep.large_spikes), nan)
        clean = railldv.separate(vib + noise, FS_HZ, params)
        assert pearson_correlation(sep.vibration, clean.vibration) > 0.99
    x[:600] = np.nan
    with pytest.raises(InputSignalError, match="finite"):
        railldv.separate(x, FS_HZ)


def test_constant_signal():
    sep = railldv.separate(np.full(720, 3e-3), FS_HZ)
    assert np.allclose(sep.vibration, 3e-3, rtol=1e-12)
    assert np.allclose(sep.noise, 0.0, atol=1e-15)
    zero = railldv.separate(np.zeros(720), FS_HZ)
    assert np.array_equal(zero.vibration, np.zeros(720))


def test_scale_invariance():
    x = np.sum(sleeper_signal(720, 7, "low"), axis=0)
    unit = railldv.separate(x / np.max(np.abs(x)), FS_HZ)
    for scale in (1e-300, 1e300):
        sep = railldv.separate(x / np.max(np.abs(x)) * scale, FS_HZ)
        assert np.allclose(sep.vibration / scale, unit.vibration, rtol=1e-9, atol=1e-12)
        assert np.array_equal(sep.labelled, unit.labelled)


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, st.integers(129, 600),
              elements=st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False)))
def test_any_finite_input_gives_finite_output_property(x):
    for params in (PAPER, SeparationParams()):
        sep = railldv.separate(x, FS_HZ, params)
        for arr in (sep.vibration, sep.noise, sep.imputed, sep.large_spikes, sep.small_spikes):
            assert arr.shape == x.shape and np.isfinite(arr).all()
        assert params.method != "paper" or sep.labelled.sum() == spike_count(x.shape[0], 25)
        assert_separation_invariants(x, sep, FS_HZ, params)


@pytest.mark.parametrize("method", ["paper", "robust"])
def test_a_step_between_the_largest_floats_saturates(method):
    """The filters overshoot a step by a few per cent: beyond +-DBL_MAX it saturates there
    (no overflow warning, no inf), and the rest of the step is SciPy's filter."""
    big = np.finfo(float).max
    x = np.r_[np.full(200, big), np.full(200, -big)]
    sep = railldv.separate(x, FS_HZ, {"method": method})
    for arr in (sep.vibration, sep.noise, sep.imputed, sep.large_spikes, sep.small_spikes):
        assert np.isfinite(arr).all()
    unit = railldv.separate(x / big, FS_HZ, {"method": method})
    inside = np.abs(unit.vibration) < 0.99  # representable after scaling back
    np.testing.assert_allclose(sep.vibration[inside] / big, unit.vibration[inside],
                               rtol=1e-12, atol=1e-15)
    assert np.all(np.abs(sep.vibration[~inside]) >= 0.98 * big)


@pytest.mark.parametrize("method", ["paper", "robust"])
@pytest.mark.parametrize("fs_hz", [20e3, FS_HZ])
def test_a_detail_162_decades_below_a_spike_stays_finite(method, fs_hz):
    """Found by hypothesis: zero but for 3.5e175 and 1e14 (1e-162 of it after scaling,
    so its square underflows) gave an innovation variance of 0 and NaN output."""
    x = np.zeros(158)
    x[0], x[44] = 3.5e175, 1e14
    sep = railldv.separate(x, fs_hz, {"method": method})
    assert np.isfinite(sep.vibration).all() and np.isfinite(sep.noise).all()
    assert_separation_invariants(x, sep, fs_hz, sep.params)
    small = railldv.separate(x / 3.5e175, fs_hz, {"method": method})
    np.testing.assert_allclose(sep.vibration / 3.5e175, small.vibration, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(
    data=st.data(),
    p=st.integers(0, 5), d=st.integers(0, 2), q=st.integers(0, 2),
    percent=st.floats(0, 60),
)
def test_any_orders_and_percentages_property(data, p, d, q, percent):
    params = SeparationParams(ar_order=p, diff_order=d, ma_order=q, spike_percent=percent,
                              method="paper")
    n = data.draw(st.integers(minimum_length(params), 400))
    x = data.draw(arrays(np.float64, n, elements=st.floats(-1e3, 1e3, allow_nan=False)))
    sep = railldv.separate(x, FS_HZ, params)
    assert np.isfinite(sep.vibration).all() and np.isfinite(sep.noise).all()
    assert sep.labelled.sum() == spike_count(n, percent)
    # share P %: round-half-up of P N / 100, so within half a sample of it
    assert abs(sep.labelled.sum() - percent * n / 100) <= 0.5
    assert_separation_invariants(x, sep, FS_HZ, params)


@pytest.mark.parametrize("d", [1, 2])
@pytest.mark.parametrize("percent", [0.0, 10.0, 25.0, 33.4, 50.0, 55.0, 60.0])
def test_minimum_length_leaves_a_run_to_start_the_imputation(d, percent):
    # the worst labelling for Step 2: a constant segment, every R_d tied, so the first
    # k samples are labelled; at the minimum length (and beyond) d unlabelled samples
    # in a row remain and the separation succeeds
    params = SeparationParams(ar_order=0, diff_order=d, ma_order=0, spike_percent=percent,
                              method="paper")
    for n in range(minimum_length(params), minimum_length(params) + 4):
        sep = railldv.separate(np.zeros(n), FS_HZ, params)
        assert np.isfinite(sep.vibration).all()
        free = ~sep.labelled
        assert any(free[i : i + d].all() for i in range(n - d + 1)), n
