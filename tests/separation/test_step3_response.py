"""Step 3 through ``separate``: the measured transfer function is the zero-phase Butterworth.

A pure sine at f goes through ``railldv.separate`` with no sample labelled (P % = 0, so
x1 = x0); the vibration x2 and the small spikes xi2 are fitted by a sine and a cosine at f
in the middle of the segment (away from the end effects). The expectation is computed
here, independently of railldv's filter code:

- from ``scipy.signal.butter`` + ``sosfreqz``: forwards and backwards, the amplitude gain
  is |H(f)|^2 and the phase zero;
- from the closed form of the bilinear Butterworth, |H|^2 = 1 / (1 + (tan(pi f / fs) /
  tan(pi f_c / fs))^(2 n)): at the cut-off exactly 1/2, an amplitude (and power) loss of
  20 log10(1/2) = -6.02 dB, with the complementary high-pass also 1/2 there.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

import railldv
from railldv.config import SeparationParams

FS_HZ = 100e3
N = 20_000  # 0.2 s
MIDDLE = slice(N // 4, 3 * N // 4)


def _fit(y: np.ndarray, f_hz: float) -> tuple[float, float]:
    """(in-phase, quadrature) amplitudes of y against sin(2 pi f t), cos(2 pi f t)."""
    t = np.arange(N)[MIDDLE] / FS_HZ
    basis = np.column_stack([np.sin(2 * np.pi * f_hz * t), np.cos(2 * np.pi * f_hz * t)])
    coef, *_ = np.linalg.lstsq(basis, y[MIDDLE], rcond=None)
    return float(coef[0]), float(coef[1])


def _scipy_gain2(f_hz, cutoff_hz, order, btype) -> float:
    sos = signal.butter(order, cutoff_hz, btype=btype, fs=FS_HZ, output="sos")
    _, h = signal.sosfreqz(sos, worN=[f_hz], fs=FS_HZ)
    return float(np.abs(h[0]) ** 2)


def _closed_gain2(f_hz, cutoff_hz, order, btype) -> float:
    r = (np.tan(np.pi * f_hz / FS_HZ) / np.tan(np.pi * cutoff_hz / FS_HZ)) ** (2 * order)
    return float(1 / (1 + r) if btype == "lowpass" else r / (1 + r))


def _params(**kw) -> SeparationParams:
    # the paper's method: with P = 0 nothing is labelled and x1 = x0, so this is Step 3 alone
    return SeparationParams(spike_percent=0.0, ar_order=2, diff_order=0, ma_order=0,
                            method="paper", **kw)


@pytest.mark.parametrize("f_high_hz", [2000.0, 300.0])
@pytest.mark.parametrize("ratio", [0.1, 1.0, 10.0])
def test_step3_gain_is_the_squared_butterworth_magnitude(f_high_hz, ratio):
    f = ratio * f_high_hz
    amplitude = 3e-3
    x = amplitude * np.sin(2 * np.pi * f * np.arange(N) / FS_HZ)
    params = _params(f_high_hz=f_high_hz)
    sep = railldv.separate(x, FS_HZ, params)
    assert not sep.labelled.any() and np.array_equal(sep.imputed, x)
    low = _scipy_gain2(f, f_high_hz, params.filter_order, "lowpass")
    high = _scipy_gain2(f, f_high_hz, params.filter_order, "highpass")
    assert low == pytest.approx(_closed_gain2(f, f_high_hz, 4, "lowpass"), rel=1e-9, abs=1e-14)
    assert high == pytest.approx(_closed_gain2(f, f_high_hz, 4, "highpass"), rel=1e-9,
                                 abs=1e-14)
    vib_in, vib_quad = _fit(sep.vibration, f)
    spk_in, spk_quad = _fit(sep.small_spikes, f)
    # amplitude gain |H|^2 (zero phase: no quadrature part), to 1e-4 of the input
    assert vib_in / amplitude == pytest.approx(low, abs=1e-4)
    assert spk_in / amplitude == pytest.approx(high, abs=1e-4)
    assert abs(vib_quad) < 1e-4 * amplitude and abs(spk_quad) < 1e-4 * amplitude
    if ratio == 1.0:  # -6.02 dB at the cut-off, in both branches
        assert 20 * np.log10(vib_in / amplitude) == pytest.approx(-6.0206, abs=2e-3)
        assert 20 * np.log10(spk_in / amplitude) == pytest.approx(-6.0206, abs=2e-3)
    elif ratio == 0.1:  # the vibration band passes, the small spikes are nearly nothing
        assert vib_in / amplitude > 0.9999 and abs(spk_in) < 1e-4 * amplitude
    else:  # 10 f_H: 160 dB down in the vibration (order 4, twice)
        assert abs(vib_in) < 1e-4 * amplitude and spk_in / amplitude > 0.9999
    # the noise is xi2 (nothing labelled), x2 + xi2 = x1 in the middle (power complementary)
    np.testing.assert_array_equal(sep.noise, sep.small_spikes)
    np.testing.assert_allclose((sep.vibration + sep.small_spikes)[MIDDLE], x[MIDDLE],
                               atol=1e-6 * amplitude)


@pytest.mark.parametrize("ratio", [0.1, 1.0, 10.0])
def test_band_pass_low_edge_is_a_zero_phase_butterworth_high_pass(ratio):
    f_low, f_high = 50.0, 1500.0  # the laboratory band (vtrack-lab)
    f = ratio * f_low
    x = np.sin(2 * np.pi * f * np.arange(N) / FS_HZ)
    params = _params(f_low_hz=f_low, f_high_hz=f_high)
    sep = railldv.separate(x, FS_HZ, params)
    expected = (_scipy_gain2(f, f_low, 4, "highpass") * _scipy_gain2(f, f_high, 4, "lowpass"))
    got, quad = _fit(sep.vibration, f)
    assert got == pytest.approx(expected, abs=2e-4)
    assert abs(quad) < 2e-4
    if ratio == 1.0:
        assert expected == pytest.approx(0.5, abs=1e-6)
