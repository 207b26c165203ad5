"""Step 3: our zero-phase SOS filter equals SciPy's; power complementarity; validation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from railldv.errors import InputSignalError, InvalidParameterError
from railldv.separation.filters import (
    band_pass,
    butterworth,
    check_band,
    pad_length,
    sosfiltfilt_odd_two,
    split_bands,
    zero_phase,
)

FS = 100e3


@pytest.mark.parametrize("n", [40, 720, 7200])
@pytest.mark.parametrize(("cutoff", "btype"), [(2000.0, "lowpass"), (2000.0, "highpass"),
                                               (50.0, "highpass"), (300.0, "lowpass")])
def test_equals_scipy_sosfiltfilt(n, cutoff, btype):
    x = np.cumsum(np.random.default_rng(n).standard_normal(n))
    sos, _ = butterworth(4, cutoff, FS, btype)
    expected = signal.sosfiltfilt(sos.copy(), x, padtype="odd", padlen=pad_length(n, cutoff, FS))
    assert np.allclose(zero_phase(x, cutoff, FS, 4, btype), expected, rtol=1e-12, atol=1e-12)



@pytest.mark.parametrize("order", [1, 2, 3, 5, 6, 9, 12])
@pytest.mark.parametrize("n", [2, 3, 720])
def test_every_order_equals_scipy_sosfiltfilt(order, n):
    # Sections run two at a time (an identity section pads odd counts: orders 1, 5, 9).
    x = np.cumsum(np.random.default_rng(order * n).standard_normal(n))
    for cutoff, btype in ((300.0, "lowpass"), (80.0, "highpass")):
        sos, _ = butterworth(order, cutoff, FS, btype)
        expected = signal.sosfiltfilt(sos.copy(), x, padtype="odd",
                                      padlen=pad_length(n, cutoff, FS))
        got = zero_phase(x, cutoff, FS, order, btype)
        assert np.allclose(got, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))


@pytest.mark.parametrize("order", [1, 4, 5])
def test_two_cascades_in_one_pass_equal_scipy_one_at_a_time(order):
    x = np.cumsum(np.random.default_rng(order).standard_normal(3000))
    low, low_zi = butterworth(order, 300.0, FS, "lowpass")
    high, high_zi = butterworth(order, 300.0, FS, "highpass")
    pad = pad_length(x.shape[0], 300.0, FS)
    got_low, got_high = sosfiltfilt_odd_two(low, low_zi, high, high_zi, x, pad)
    for got, sos in ((got_low, low), (got_high, high)):
        expected = signal.sosfiltfilt(sos.copy(), x, padtype="odd", padlen=pad)
        assert np.allclose(got, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))


def test_padding_rule():
    assert pad_length(7200, 2000.0, FS) == 150  # three periods of the cut-off
    assert pad_length(720, 50.0, FS) == 719  # capped at N - 1
    assert pad_length(1, 2000.0, FS) == 0


def test_lowpass_and_highpass_are_power_complementary():
    # |H_LP|^2 + |H_HP|^2 = 1 for digital Butterworth filters at the same cut-off.
    for order in (1, 4, 8):
        freqs = np.linspace(1, 49_000, 500)
        _, h_lp = signal.sosfreqz(butterworth(order, 2000.0, FS, "lowpass")[0], freqs, fs=FS)
        _, h_hp = signal.sosfreqz(butterworth(order, 2000.0, FS, "highpass")[0], freqs, fs=FS)
        assert np.allclose(np.abs(h_lp) ** 2 + np.abs(h_hp) ** 2, 1.0, atol=1e-9)


def test_zero_phase_gain_is_squared_magnitude():
    # A tone in steady state is scaled by |H(f)|^2 and not shifted.
    n, f0 = 20_000, 1500.0
    t = np.arange(n) / FS
    x = np.sin(2 * np.pi * f0 * t)
    y = zero_phase(x, 2000.0, FS, 4, "lowpass")
    gain = 1.0 / (1.0 + (np.tan(np.pi * f0 / FS) / np.tan(np.pi * 2000.0 / FS)) ** 8)
    middle = slice(2000, -2000)
    assert np.allclose(y[middle], gain * x[middle], atol=1e-6)


def test_split_bands_sums_back_to_the_input():
    rng = np.random.default_rng(3)
    for n in (720, 7200):
        x = np.cumsum(rng.standard_normal(n)) * 1e-4 + 1e-3 * rng.standard_normal(n)
        x2, xi2 = split_bands(x, FS, 0.0, 2000.0, 4)
        err = np.max(np.abs(x2 + xi2 - x)) / np.std(x)
        assert err < 1e-3, err


def test_band_pass_is_the_cascade_of_high_pass_and_low_pass():
    x = np.random.default_rng(4).standard_normal(5000)
    x2, xi2 = split_bands(x, FS, 50.0, 1500.0, 4)
    cascade = zero_phase(zero_phase(x, 1500.0, FS, 4, "lowpass"), 50.0, FS, 4, "highpass")
    assert np.array_equal(x2, cascade)
    assert np.array_equal(xi2, zero_phase(x, 1500.0, FS, 4, "highpass"))


@pytest.mark.parametrize(("f_low", "f_high", "n"), [(50.0, 1500.0, 5000), (0.0, 2000.0, 720),
                                                   (80.0, 300.0, 64)])
def test_public_band_pass_is_step_3s_vibration_filter(f_low, f_high, n):
    # band_pass is x2 of split_bands bit for bit, and what scipy gives for the same cascade
    # (the trackside comparison used scipy before).
    x = np.cumsum(np.random.default_rng(n).standard_normal(n)) * 1e-4
    got = band_pass(x, FS, f_low, f_high, 4)
    assert np.array_equal(got, split_bands(x, FS, f_low, f_high, 4)[0])
    expected = signal.sosfiltfilt(butterworth(4, f_high, FS, "lowpass")[0].copy(), x,
                                  padtype="odd", padlen=pad_length(n, f_high, FS))
    if f_low > 0:
        expected = signal.sosfiltfilt(butterworth(4, f_low, FS, "highpass")[0].copy(), expected,
                                      padtype="odd", padlen=pad_length(n, f_low, FS))
    assert np.allclose(got, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))
    as_list = band_pass(list(x.astype(np.float32)), FS, f_low, f_high, 4)
    assert as_list.dtype == np.float64 and as_list.shape == (n,)


def test_band_pass_rejects_what_it_cannot_filter():
    x = np.ones(100)
    for bad in (np.array([]), np.ones((10, 10)), np.r_[x, np.nan]):
        with pytest.raises(InputSignalError, match="band_pass"):
            band_pass(bad, FS, 50.0, 1500.0, 4)
    with pytest.raises(InvalidParameterError, match="Nyquist"):
        band_pass(x, FS, 0.0, 50_000.0, 4)


def test_band_checks():
    check_band(0.0, 2000.0, FS)
    with pytest.raises(InvalidParameterError, match="Nyquist"):
        check_band(0.0, 50_000.0, FS)
    with pytest.raises(InvalidParameterError, match="below f_high_hz"):
        check_band(2000.0, 2000.0, FS)
    with pytest.raises(InvalidParameterError, match="fs_hz"):
        check_band(0.0, 10.0, float("nan"))
