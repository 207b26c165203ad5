"""Front end: FIR low-pass at f_C, then alias-free resampling onto fs (errors measured)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import freqz

from railldv.config import load_config
from railldv.errors import InvalidParameterError
from railldv.speckle import simulate_speckle
from railldv.speckle.frontend import (
    FRONT_END_ATTENUATION_DB,
    apply_front_end,
    front_end_taps,
    resampler,
)

INTERNAL_HZ = 585_137.3  # not a rational multiple of fs, as at 2 km/h
FS_HZ = 100e3


def test_front_end_fir_is_a_zero_phase_low_pass_at_fc():
    taps = front_end_taps(100e3, INTERNAL_HZ)
    assert taps.size % 2 == 1
    np.testing.assert_allclose(taps, taps[::-1], rtol=0, atol=1e-18)  # linear, centred phase
    f = np.linspace(0, INTERNAL_HZ / 2, 4001)
    _, h = freqz(taps, worN=f, fs=INTERNAL_HZ)
    mag = np.abs(h)
    assert mag[0] == pytest.approx(1.0, abs=2e-3)
    assert np.interp(100e3, f, mag) == pytest.approx(0.5, abs=5e-3)  # -6 dB at f_C
    assert np.max(np.abs(mag[f <= 90e3] - 1)) < 2e-3  # pass band
    stop_db = 20 * np.log10(np.max(mag[f >= 110e3]))
    assert stop_db < -FRONT_END_ATTENUATION_DB + 1
    # applied centred: a delayed impulse comes out at the same sample
    x = np.zeros(1001)
    x[500] = 1.0
    y = apply_front_end(x, taps)
    half = (taps.size - 1) // 2
    assert np.argmax(y) + half == 500


def test_cut_off_above_internal_nyquist_is_refused():
    with pytest.raises(InvalidParameterError, match="internal Nyquist"):
        front_end_taps(300e3, INTERNAL_HZ)
    # at 0.5 km/h the internal rate m / tau_C is 146 kHz: f_C = 100 kHz is above its Nyquist
    with pytest.raises(InvalidParameterError, match=r"speckle.cutoff_hz .* internal Nyquist"):
        simulate_speckle(load_config("vtrack"), 0.5, 0.01)


def test_tabulated_kernel_matches_the_exact_kernel():
    rs = resampler(FS_HZ, INTERNAL_HZ)
    t = np.random.default_rng(0).uniform(-1.1, 1.1, 2000) * rs.half_width_s
    exact = rs.kernel(t)
    # the table through the resampler: one unit sample at t_j = 0, one output at t
    unit = np.array([0.0, 1.0, 0.0])
    tab = np.array([rs(unit, -1.0, 1.0, np.array([ti]))[0] for ti in t])
    assert np.max(np.abs(tab - exact)) / rs.kernel(np.zeros(1))[0] < 1e-6  # measured 2e-7
    assert np.all(exact[np.abs(t) > rs.half_width_s] == 0)


def _sine_through(rs, f_hz, n_out=400):
    dt = 1.0 / INTERNAL_HZ
    t0 = -2 * rs.half_width_s
    n_in = int((n_out / FS_HZ + 4 * rs.half_width_s) / dt) + 2
    t_in = t0 + dt * np.arange(n_in)
    t_out = np.arange(n_out) / FS_HZ
    return rs(np.sin(2 * np.pi * f_hz * t_in + 0.3), t0, dt, t_out), t_out


def test_resampler_passes_the_band_and_rejects_aliases():
    rs = resampler(FS_HZ, INTERNAL_HZ)
    # pass band to 0.4 fs: measured error <= 9e-5 of the amplitude
    for f in (0.0, 1e3, 10e3, 35e3, 40e3):
        y, t = _sine_through(rs, f)
        np.testing.assert_allclose(y, np.sin(2 * np.pi * f * t + 0.3), rtol=0, atol=1e-4)
    # everything that would fold below fs/2 when sampled at fs is attenuated >= 80 dB
    # (measured <= 3.6e-5, -89 dB)
    for f in (50e3, 60e3, 99e3, 130e3, 210e3):
        y, _ = _sine_through(rs, f)
        assert np.max(np.abs(y)) < 1e-4, f
    # upsampling (fs above the internal rate) band-limits at the internal Nyquist
    up = resampler(2e6, INTERNAL_HZ)
    assert up.cutoff_hz == pytest.approx(0.45 * INTERNAL_HZ)
