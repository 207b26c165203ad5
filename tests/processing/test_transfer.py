"""Force-normalised transfer functions: H1 against a known SDOF system driven by noise."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from railldv.errors import InvalidParameterError
from railldv.processing.transfer import h1_transfer, segment_samples, sleeper_transfer
from railldv.rng import generator

FS_HZ = 20_000.0
MASS_KG, F0_HZ, ZETA = 140.0, 120.0, 0.08


def _sdof_velocity_system():
    """Velocity per force of m x'' + c x' + k x = F: H(s) = s / (m s^2 + c s + k), ZOH-
    discretised (exact for an input held over each sample)."""
    w0 = 2 * np.pi * F0_HZ
    num, den = [1.0, 0.0], [MASS_KG, 2 * ZETA * w0 * MASS_KG, MASS_KG * w0 * w0]
    b, a, _ = signal.cont2discrete((num, den), 1 / FS_HZ, method="zoh")
    return np.ravel(b), np.ravel(a)


def _closed_form(freq_hz: np.ndarray) -> np.ndarray:
    b, a = _sdof_velocity_system()
    _, h = signal.freqz(b, a, worN=freq_hz, fs=FS_HZ)
    return h


def _drive(n: int, seed: int, noise_m_s: float = 0.0):
    rng = generator(seed, "test-transfer")
    force = 1e3 * rng.standard_normal(n)
    b, a = _sdof_velocity_system()
    response = signal.lfilter(b, a, force)
    noise = noise_m_s * rng.standard_normal(n)
    return response, response + noise, force


def test_h1_matches_the_sdof_closed_form_in_magnitude_and_phase():
    _, measured, force = _drive(2**18, seed=1)
    est = h1_transfer(measured, force, FS_HZ, 8192)
    band = (est.freq_hz > 20) & (est.freq_hz < 2000)
    exact = _closed_form(est.freq_hz[band])
    # 2.4 Hz bins: the Hann window's leakage is small against the 19 Hz (2 zeta f0) resonance
    np.testing.assert_allclose(np.abs(est.h1[band]), np.abs(exact), rtol=0.08)
    np.testing.assert_allclose(np.angle(est.h1[band] / exact), 0.0, atol=0.08)
    assert est.coherence[band].min() > 0.95  # noise-free: the force explains the response


def test_output_noise_leaves_h1_unbiased_and_lowers_coherence_as_predicted():
    clean, measured, force = _drive(2**19, seed=2, noise_m_s=2e-4)
    est = h1_transfer(measured, force, FS_HZ, 8192)
    band = (est.freq_hz > 60) & (est.freq_hz < 1500)
    exact = _closed_form(est.freq_hz[band])
    # coherence closed form: |H|^2 S_FF / (|H|^2 S_FF + S_NN), white force and noise
    s_ff = 2 * 1e6 / FS_HZ
    s_nn = 2 * (2e-4) ** 2 / FS_HZ
    expect = np.abs(exact) ** 2 * s_ff / (np.abs(exact) ** 2 * s_ff + s_nn)
    np.testing.assert_allclose(est.coherence[band], expect, atol=0.08)
    # the level error stays within the coherence-derived 1-sigma (4 sigma, 95 % of bins)
    err_db = 20 * np.log10(np.abs(est.h1[band]) / np.abs(exact))
    sigma = est.level_sigma_db()[band]
    assert np.mean(np.abs(err_db) < 4 * sigma + 0.5) > 0.95
    assert abs(np.median(err_db)) < 0.3  # unbiased
    assert np.mean(clean**2) > 0  # the system was driven


def test_sigma_from_coherence_predicts_the_scatter_over_independent_trials():
    freq = None
    errors, sigmas = [], []
    for seed in range(40):
        _, measured, force = _drive(16384, seed=100 + seed, noise_m_s=1e-3)
        est = h1_transfer(measured, force, FS_HZ, 2048)
        freq = est.freq_hz
        band = (freq > 300) & (freq < 1500)  # low-coherence region, far from resonance
        errors.append(20 * np.log10(np.abs(est.h1[band]) / np.abs(_closed_form(freq[band]))))
        sigmas.append(est.level_sigma_db()[band])
    observed = np.std(np.concatenate(errors))
    predicted = np.sqrt(np.mean(np.concatenate(sigmas) ** 2))
    assert 0.6 < observed / predicted < 1.6


def test_per_sleeper_levels_follow_each_window_gain():
    rng = generator(3, "test-transfer-sleepers")
    fs, spacing, speed = FS_HZ, 0.6, 5.0
    n_sleepers = 12
    gains = np.where(np.arange(n_sleepers) == 5, 0.05, 1.0)  # one "missing pad"
    pitch = int(spacing / speed * fs)
    force = 1e3 * rng.standard_normal(pitch * (n_sleepers + 2))
    b, a = _sdof_velocity_system()
    velocity = np.zeros_like(force)
    for i in range(n_sleepers + 2):
        sl = slice(i * pitch, (i + 1) * pitch)
        g = gains[i - 1] if 1 <= i <= n_sleepers else 1.0
        velocity[sl] = g * signal.lfilter(b, a, force[sl])
    centres = (np.arange(n_sleepers) + 1.5) * pitch / fs
    edges = np.array([80.0, 160.0, 300.0])
    out = sleeper_transfer(velocity, force, fs, 0.0, centres, np.full(n_sleepers, speed),
                           spacing, edges)
    drop = np.median(out.level_db, axis=0) - out.level_db[5]
    np.testing.assert_allclose(drop, -20 * np.log10(0.05), atol=1.5)
    # the LDV level over the pitch falls by as much (same force, no noise)
    ldv_drop = np.median(out.ldv_db, axis=0) - out.ldv_db[5]
    np.testing.assert_allclose(ldv_drop, -20 * np.log10(0.05), atol=1.5)
    assert np.all(out.n_segments >= 3)
    assert segment_samples(fs, 80.0) == 500


def test_bad_inputs_are_refused():
    with pytest.raises(InvalidParameterError, match="one length"):
        h1_transfer(np.zeros(100), np.zeros(99), FS_HZ, 32)
    with pytest.raises(InvalidParameterError, match="nperseg"):
        h1_transfer(np.zeros(100), np.zeros(100), FS_HZ, 200)


def test_passage_level_of_white_noise_is_its_one_sided_psd():
    """White noise of variance s^2 sampled at fs: one-sided PSD 2 s^2 / fs everywhere."""
    rng = generator(4, "test-transfer-white")
    fs, spacing, speed, sigma = FS_HZ, 0.6, 2.0, 3e-3
    n_sleepers = 20
    pitch = int(spacing / speed * fs)
    velocity = sigma * rng.standard_normal(pitch * (n_sleepers + 2))
    centres = (np.arange(n_sleepers) + 1.5) * pitch / fs
    edges = np.array([80.0, 160.0, 300.0])
    out = sleeper_transfer(velocity, None, fs, 0.0, centres, np.full(n_sleepers, speed),
                           spacing, edges)
    expect_db = 10 * np.log10(2 * sigma**2 / fs)
    np.testing.assert_allclose(np.median(out.ldv_db, axis=0), expect_db, atol=0.5)
    assert np.isnan(out.level_db).all()  # no force: no transfer function


def test_decimated_spectra_are_the_full_rate_welch_in_every_band():
    """The pitch is decimated before its Welch PSD and H1 (q divides the segment length,
    so the bins are the same): a coloured response and its force read as scipy's Welch
    and CSD at the full rate, within 0.05 dB."""
    rng = generator(5, "test-transfer-decimated")
    fs, spacing, speed = 100_000.0, 0.6, 20.0 / 3.6
    n_sleepers = 6
    pitch = int(spacing / speed * fs)
    force = 1e3 * rng.standard_normal(pitch * (n_sleepers + 2))
    lowpass = signal.butter(2, 400.0, fs=fs, output="sos")
    force = signal.sosfilt(lowpass, force)  # the contact force of the simulator: low-pass
    b, a = signal.butter(2, [100.0, 200.0], "bandpass", fs=fs)
    velocity = signal.lfilter(b, a, force) + 1e-3 * signal.sosfilt(
        lowpass, rng.standard_normal(force.size))
    centres = (np.arange(n_sleepers) + 1.5) * pitch / fs
    edges = np.array([80.0, 111.0, 155.0, 216.0, 300.0])
    out = sleeper_transfer(velocity, force, fs, 0.0, centres, np.full(n_sleepers, speed),
                           spacing, edges)
    nperseg = segment_samples(fs, edges[0])
    kw = {"fs": fs, "window": "hann", "nperseg": nperseg, "noverlap": nperseg // 2,
          "detrend": "constant"}
    for i, tc in enumerate(centres):
        lo = int(np.ceil((tc - spacing / 2 / speed) * fs))
        hi = int(np.floor((tc + spacing / 2 / speed) * fs))
        freq, s_xx = signal.welch(velocity[lo:hi], **kw)
        _, s_ff = signal.welch(force[lo:hi], **kw)
        _, s_fx = signal.csd(force[lo:hi], velocity[lo:hi], **kw)
        for k in range(edges.size - 1):
            inside = (freq >= edges[k]) & (freq <= edges[k + 1])
            ldv_db = 10 * np.log10(s_xx[inside].mean())
            tf_db = 10 * np.log10(np.mean(np.abs(s_fx[inside] / s_ff[inside]) ** 2))
            assert out.ldv_db[i, k] == pytest.approx(ldv_db, abs=0.05)
            assert out.level_db[i, k] == pytest.approx(tf_db, abs=0.05)
    assert np.all(out.n_segments == 7)  # 108 ms of 25 ms segments, half overlapping


@pytest.mark.parametrize("nperseg", [100, 75, 8])
def test_welch_psd_is_scipys_welch(nperseg):
    rng = generator(6, "test-transfer-welch")
    x = np.cumsum(rng.standard_normal(10 * nperseg + 3))  # red noise with a mean and drift
    from railldv.processing.transfer import _welch_kwargs, welch_psd

    freq, psd = welch_psd(x, 4000.0, nperseg)
    ref_freq, ref = signal.welch(x, **_welch_kwargs(4000.0, nperseg))
    np.testing.assert_allclose(freq, ref_freq, rtol=1e-12)
    np.testing.assert_allclose(psd, ref, rtol=1e-9)
