"""Front end: the f_C low-pass, sampled at fs or anti-aliased first (errors measured)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import freqz

from railldv.config import load_config
from railldv.errors import InvalidParameterError
from railldv.speckle import simulate_speckle, simulate_speckle_diagnostics
from railldv.speckle.frontend import (
    FRONT_END_ATTENUATION_DB,
    acquisition_stages,
    apply_front_end,
    front_end_taps,
    grid_taps,
    resampler,
    sampling_kernel,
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


def test_sampling_kernel_is_the_fc_low_pass_and_lets_the_band_above_fs_2_fold():
    kernel = sampling_kernel(100e3, INTERNAL_HZ)
    assert kernel.cutoff_hz == 100e3
    # below the transition band (0.9 f_C) a sine is reproduced at the sample times,
    # whether or not it lies below fs / 2: 70 kHz appears at 30 kHz, as on a DAQ card
    # without an anti-alias filter (measured error <= 1.0e-3 at 88 kHz, the 60 dB ripple)
    for f in (0.0, 2e3, 30e3, 70e3, 88e3):
        y, t = _sine_through(kernel, f)
        np.testing.assert_allclose(y, np.sin(2 * np.pi * f * t + 0.3), rtol=0, atol=2e-3)
    alias, t = _sine_through(kernel, 70e3)
    np.testing.assert_allclose(alias, -np.sin(2 * np.pi * 30e3 * t - 0.3), rtol=0, atol=2e-3)
    # beyond 1.1 f_C the stop band: >= 60 dB down (measured 9.4e-4 at 110 kHz)
    for f in (110e3, 150e3, 250e3):
        y, _ = _sine_through(kernel, f)
        assert np.max(np.abs(y)) < 1e-3, f
    # on the internal grid it is an odd, centred FIR with unit DC gain
    taps = grid_taps(kernel, INTERNAL_HZ)
    assert taps.size % 2 == 1 and taps.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(taps, taps[::-1], rtol=0, atol=1e-18)


def test_acquisition_models_select_their_stages():
    taps, kernel = acquisition_stages("sampled", 100e3, FS_HZ, INTERNAL_HZ)
    assert taps.size == 1 and kernel.cutoff_hz == 100e3
    taps, kernel = acquisition_stages("anti-aliased", 100e3, FS_HZ, INTERNAL_HZ)
    assert taps.size > 1 and kernel.cutoff_hz == pytest.approx(0.45 * FS_HZ)
    with pytest.raises(InvalidParameterError, match="acquisition"):
        acquisition_stages("decimated", 100e3, FS_HZ, INTERNAL_HZ)


def test_sampled_noise_is_the_filtered_internal_signal_at_the_sample_times():
    cfg = load_config("vtrack")
    d = simulate_speckle_diagnostics(cfg, 20.0, 2e-3, seed=3, task=2)
    # the internal base is 58x oversampled for f_C: linear interpolation of the filtered
    # internal signal is the reference (measured max error 0.07 % of its std)
    reference = np.interp(d.output_time_s, d.xi_time_s, d.xi_filtered_m_s)
    scale = np.std(reference)
    assert np.max(np.abs(d.noise_m_s - reference)) < 0.01 * scale
    # point sampling keeps the filtered signal's power; the anti-aliased record loses
    # the band 0.45 fs ... f_C (measured 12 % less power at 20 km/h)
    aa = simulate_speckle_diagnostics(
        load_config("vtrack", overrides={"speckle.acquisition": "anti-aliased"}),
        20.0, 2e-3, seed=3, task=2)
    _, i_aa, i_d = np.intersect1d(aa.step, d.step, return_indices=True)
    assert i_d.size == d.step.size
    np.testing.assert_allclose(aa.xi_filtered_m_s[i_aa], d.xi_filtered_m_s[i_d], rtol=0,
                               atol=5e-3 * scale)
    assert np.var(aa.noise_m_s) < 0.95 * np.var(d.noise_m_s)
