"""Metrics against closed forms; clear errors on bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railldv.errors import InputSignalError
from railldv.metrics import pearson_correlation, rms, rms_error, snr_db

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
