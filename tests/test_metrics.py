"""Metrics against closed forms; clear errors on bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railldv.errors import InputSignalError
from railldv.metrics import (
    nan_pearson_correlation,
    nan_rms,
    pearson_correlation,
    pooled_rms,
    rms,
    rms_error,
    snr_db,
    snr_db_from_rms,
)

N = 1000
T = np.arange(N) / N  # ten whole periods of the 10-cycle tones below


def _tone(amplitude, cycles=10, phase=0.0):
    return amplitude * np.sin(2 * np.pi * cycles * T + phase)


def test_rms_closed_forms():
    assert rms(_tone(3.0)) == pytest.approx(3.0 / math.sqrt(2), rel=1e-12)
    assert rms(np.full(7, -2.0)) == pytest.approx(2.0, rel=1e-15)
    assert rms(np.zeros(5)) == 0.0
    assert rms(np.array([3.0, 4.0])) == pytest.approx(math.sqrt(12.5))
    # No overflow or underflow at the ends of the float range.
    assert rms(_tone(1e200)) == pytest.approx(1e200 / math.sqrt(2), rel=1e-12)
    assert rms(_tone(1e-200)) == pytest.approx(1e-200 / math.sqrt(2), rel=1e-12)


def test_rms_error_closed_form():
    # sin and a shifted copy: RMS of the difference = A sqrt(2) |sin(phi / 2)|... / sqrt(2)
    phi = 0.3
    err = rms_error(_tone(2.0), _tone(2.0, phase=phi))
    assert err == pytest.approx(2.0 * 2 * abs(math.sin(phi / 2)) / math.sqrt(2), rel=1e-10)
    assert rms_error(np.ones(4), np.ones(4)) == 0.0


def test_pearson_closed_forms():
    x = np.random.default_rng(0).standard_normal(200)
    assert pearson_correlation(x, 3 * x + 1) == pytest.approx(1.0, abs=1e-12)
    assert pearson_correlation(x, -0.5 * x) == pytest.approx(-1.0, abs=1e-12)
    # Over whole periods sin and cos are uncorrelated; a phase shift phi gives cos(phi).
    assert pearson_correlation(_tone(1.0), _tone(5.0, phase=np.pi / 2)) == pytest.approx(
        0.0, abs=1e-12)
    assert pearson_correlation(_tone(1.0), _tone(2.0, phase=0.7)) == pytest.approx(
        math.cos(0.7), rel=1e-10)
    y = np.random.default_rng(1).standard_normal(200)
    assert pearson_correlation(x, y) == pytest.approx(np.corrcoef(x, y)[0, 1], rel=1e-12)


def test_snr_closed_form():
    # Eq. 13: 20 log10(RMS ratio); tones of amplitudes 10 and 1 give exactly 20 dB.
    assert snr_db(_tone(10.0), _tone(1.0, cycles=37)) == pytest.approx(20.0, abs=1e-10)
    assert snr_db(np.ones(3), 2 * np.ones(5)) == pytest.approx(20 * math.log10(0.5))
    assert snr_db(np.ones(3), np.zeros(3)) == math.inf
    assert snr_db(np.zeros(3), np.ones(3)) == -math.inf


@pytest.mark.parametrize("func", [rms_error, pearson_correlation])
def test_pair_errors(func):
    with pytest.raises(InputSignalError, match="same length"):
        func(np.ones(3), np.ones(4))
    with pytest.raises(InputSignalError, match="empty"):
        func(np.array([]), np.array([]))
    with pytest.raises(InputSignalError, match="non-finite"):
        func(np.array([1.0, np.nan]), np.ones(2))
    with pytest.raises(InputSignalError, match="1-D"):
        func(np.ones((2, 2)), np.ones((2, 2)))


def test_single_argument_errors():
    with pytest.raises(InputSignalError, match="empty"):
        rms([])
    with pytest.raises(InputSignalError, match="real numbers"):
        rms(["a"])
    with pytest.raises(InputSignalError, match="constant"):
        pearson_correlation(np.ones(5), np.arange(5.0))
    with pytest.raises(InputSignalError, match="both zero"):
        snr_db(np.zeros(2), np.zeros(2))
    with pytest.raises(InputSignalError, match="non-finite"):
        snr_db(np.array([np.inf]), np.ones(1))


def test_nan_rms_uses_the_finite_samples_with_the_textbook_arithmetic():
    x = np.random.default_rng(2).standard_normal(1001)
    # Bit for bit the formula the per-segment tables were computed with (no rescaling).
    assert nan_rms(x) == float(np.sqrt(np.mean(x**2)))
    holed = x.copy()
    holed[[3, 500, 1000]] = [np.nan, np.inf, -np.inf]
    kept = np.delete(x, [3, 500, 1000])
    assert nan_rms(holed) == float(np.sqrt(np.mean(kept**2)))
    assert nan_rms(np.array([3.0, np.nan, 4.0])) == pytest.approx(math.sqrt(12.5), rel=1e-15)
    assert math.isnan(nan_rms(np.array([np.nan, np.nan])))
    assert math.isnan(nan_rms(np.array([])))
    assert nan_rms([1, 1, 1]) == 1.0  # integers are promoted
    single = x.astype(np.float32)
    assert nan_rms(single) == float(np.sqrt(np.mean(single**2)))  # float32 kept


def test_pooled_rms_weights_each_signal_equally():
    short, long = np.full(2, 3.0), np.full(1000, 1.0)
    assert pooled_rms([short, long]) == pytest.approx(math.sqrt((9 + 1) / 2), rel=1e-15)
    assert pooled_rms([long]) == nan_rms(long)


def test_nan_pearson_correlation():
    x = np.random.default_rng(3).standard_normal(300)
    y = 0.5 * x + np.random.default_rng(4).standard_normal(300)
    assert nan_pearson_correlation(x, y) == pytest.approx(np.corrcoef(x, y)[0, 1], rel=1e-12)
    assert nan_pearson_correlation(x, -2 * x + 1) == pytest.approx(-1.0, abs=1e-12)
    holed = y.copy()
    holed[::7] = np.nan
    ok = np.isfinite(holed)
    assert nan_pearson_correlation(x, holed) == pytest.approx(
        np.corrcoef(x[ok], y[ok])[0, 1], rel=1e-12)
    assert math.isnan(nan_pearson_correlation(np.ones(10), x[:10]))  # constant
    assert math.isnan(nan_pearson_correlation(x[:2], y[:2]))  # fewer than 3 pairs
    assert not math.isnan(nan_pearson_correlation(x[:3], y[:3]))
    with pytest.raises(InputSignalError, match="one shape"):
        nan_pearson_correlation(x, y[:-1])


def test_snr_db_from_rms_elementwise_eq_13():
    vib = np.array([[10.0, 1.0, 0.0], [2.0, np.nan, -1.0]])
    noise = np.array([1.0, 10.0, 1.0])
    out = snr_db_from_rms(vib, noise)  # broadcasts
    np.testing.assert_allclose(out[0, :2], [20.0, -20.0], rtol=1e-15)
    assert out[1, 0] == pytest.approx(20 * math.log10(2 / 1.0))
    assert np.isnan(out[0, 2]) and np.isnan(out[1, 1:]).all()  # zero, NaN, negative
    assert np.isnan(snr_db_from_rms(1.0, 0.0))
    # The same number as snr_db on the signals whose RMS values these are.
    v, n = _tone(10.0), _tone(1.0, cycles=37)
    assert float(snr_db_from_rms(rms(v), rms(n))) == pytest.approx(snr_db(v, n), rel=1e-14)
