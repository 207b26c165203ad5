"""Rail irregularity (Section 2.3): the realised spectrum is the designed Butterworth one."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from railldv.config import load_config
from railldv.dynamics import simulate_track
from railldv.dynamics.irregularity import (
    design_filter,
    designed_psd,
    generate_profile,
    noise_variance_m2,
    sampling_wavenumber,
)

PARAMS = load_config("vtrack").irregularity


def test_designed_filter_meets_the_specification():
    sos = design_filter(PARAMS)
    fs = sampling_wavenumber(PARAMS)
    k = np.array([1 / PARAMS.passband_wavelength_m, 1 / PARAMS.stopband_wavelength_m])
    _, h = signal.sosfreqz(sos, worN=k, fs=fs)
    gain_db = 20 * np.log10(np.abs(h))
    assert -PARAMS.passband_ripple_db <= gain_db[0] < 0
    assert gain_db[1] == pytest.approx(-PARAMS.stopband_attenuation_db, abs=1e-6)
    # the smallest such order: with one order less, matching h_stop at lambda_stop
    # would lose more than the allowed ripple at lambda_pass
    order = np.count_nonzero(np.abs(signal.sos2zpk(sos)[1]) > 0)
    assert order == 3
    warped = np.tan(np.pi * k / fs)
    loss_db = 10 * np.log10(1 + (warped[0] / warped[1]) ** (2 * (order - 1))
                            * (10 ** (PARAMS.stopband_attenuation_db / 10) - 1))
    assert loss_db > PARAMS.passband_ripple_db


@pytest.fixture(scope="module")
def long_profile():
    return generate_profile(PARAMS, 200.0, seed=9)


def test_welch_spectrum_matches_the_design(long_profile, table_a1):
    fs = sampling_wavenumber(PARAMS)
    k, psd = signal.welch(long_profile.z_m, fs=fs, nperseg=2**14)
    design = designed_psd(PARAMS, k)
    k_pass, k_stop = 1 / PARAMS.passband_wavelength_m, 1 / PARAMS.stopband_wavelength_m
    band = (k > 2.0) & (k < 0.5 * k_pass)
    # flat passband at the white-noise level, realised within 3 %; the level from Table A1,
    # not from the code: P_r per sample at the reference spacing lambda_stop / 2 has the
    # one-sided PSD 2 P_r (lambda_stop / 2) = 4e-16 m^2 / (1/m)
    a1 = table_a1.set_index("symbol")["value"].astype(float)
    level = 2 * 10 ** (a1["P_r"] / 10) * a1["lambda_stop"] / 2
    assert level == pytest.approx(4e-16, rel=1e-12)
    assert np.mean(psd[band]) / level == pytest.approx(1.0, rel=0.03)
    assert np.ptp(design[band]) / level < 0.01  # maximally flat: 0.35 % droop at k_pass / 2
    # realised = designed over the whole transition band, to 0.5 dB
    trans = (k > k_pass) & (k < 1.2 * k_stop)
    ratio_db = 10 * np.log10(psd[trans] / design[trans])
    smoothed = np.convolve(ratio_db, np.ones(25) / 25, mode="valid")
    assert np.max(np.abs(smoothed)) < 0.5
    # and at lambda_stop it is h_stop below the passband
    near_stop = np.abs(k - k_stop) < 20
    attenuation = 10 * np.log10(np.mean(psd[near_stop]) / level)
    assert attenuation == pytest.approx(-PARAMS.stopband_attenuation_db, abs=1.0)


def test_no_start_transient():
    """Across seeds, the first samples already have the stationary variance."""
    first = np.array([generate_profile(PARAMS, 0.005, seed=s).z_m[:8] for s in range(400)])
    sos = design_filter(PARAMS)
    impulse = signal.sosfilt(sos, np.r_[1.0, np.zeros(2**16)])
    stationary = noise_variance_m2(PARAMS) * np.sum(impulse**2)
    # a filter started from rest would give sigma^2 h_0^2 (~1e-4 of it) at the first sample
    np.testing.assert_allclose(first.var(axis=0) / stationary, 1.0, atol=0.25)


def test_one_seed_is_one_track_at_every_speed():
    cfg = load_config("vtrack", {"simulation.x_end_m": 0.3})
    slow = simulate_track(cfg, 10.0, seed=5, sleepers=[0])
    fast = simulate_track(cfg, 20.0, seed=5, sleepers=[0])
    other = simulate_track(cfg, 20.0, seed=6, sleepers=[0])
    profile = generate_profile(cfg.irregularity, cfg.track.rail_length_m, seed=5)
    for run in (slow, fast):
        np.testing.assert_array_equal(run.irregularity, profile.at(run.x_contact))
    # the 20 km/h positions are every other 10 km/h position
    n = fast.x_contact.size
    np.testing.assert_array_equal(fast.x_contact, slow.x_contact[: 2 * n : 2])
    np.testing.assert_array_equal(fast.irregularity, slow.irregularity[: 2 * n : 2])
    assert np.max(np.abs(other.irregularity - fast.irregularity)) > 0.5 * fast.irregularity.std()


def test_disabled_irregularity_is_a_smooth_rail():
    cfg = load_config("vtrack", {"irregularity.enabled": False})
    profile = generate_profile(cfg.irregularity, cfg.track.rail_length_m, seed=1)
    assert np.all(profile.z_m == 0)
    assert profile.x_m[0] < 0 < cfg.track.rail_length_m < profile.x_m[-1]


def test_profile_is_the_documented_recipe_of_the_keyed_generator():
    """White noise from generator(seed, "irregularity"), filtered, warm-up discarded."""
    from railldv.dynamics.irregularity import MARGIN_SAMPLES, warmup_samples
    from railldv.rng import generator

    length = 0.5
    profile = generate_profile(PARAMS, length, seed=21)
    n_grid = int(np.ceil(length / PARAMS.grid_spacing_m)) + 1 + 2 * MARGIN_SAMPLES
    sos = design_filter(PARAMS)
    n_warm = warmup_samples(sos)
    noise = generator(21, "irregularity").standard_normal(n_warm + n_grid)
    expected = signal.sosfilt(sos, noise * np.sqrt(noise_variance_m2(PARAMS)))[n_warm:]
    np.testing.assert_array_equal(profile.z_m, expected)
    assert profile.x_m[MARGIN_SAMPLES] == 0.0


def test_spectrum_does_not_depend_on_the_numerical_grid():
    """P_r is defined at the reference spacing, so refining the grid keeps the PSD."""
    from railldv.dynamics.irregularity import generate_profile

    coarse = PARAMS.model_copy(update={"grid_spacing_m": 1e-4})
    fine = PARAMS.model_copy(update={"grid_spacing_m": 2.5e-5})
    k = np.array([10.0, 50.0, 90.0])  # pass band [1/m]
    assert np.allclose(designed_psd(coarse, k), designed_psd(fine, k), rtol=0.01)
    levels = []
    for p in (coarse, fine):
        z = generate_profile(p, 40.0, seed=5).z_m
        kk, psd = signal.welch(z, fs=1 / p.grid_spacing_m, nperseg=int(0.5 / p.grid_spacing_m))
        band = (kk >= 20) & (kk <= 90)
        levels.append(psd[band].mean() / designed_psd(p, kk[band]).mean())
    assert levels == pytest.approx([1.0, 1.0], abs=0.1)
    assert PARAMS.reference_spacing_m == pytest.approx(PARAMS.stopband_wavelength_m / 2)


def test_a_kept_profile_is_read_only_and_the_same_draw_as_a_fresh_one():
    from railldv.dynamics.irregularity import _draw_profile

    kept = generate_profile(PARAMS, 0.5, seed=4)
    assert generate_profile(PARAMS, 0.5, seed=4) is kept
    assert not kept.z_m.flags.writeable
    np.testing.assert_array_equal(kept.z_m, _draw_profile(PARAMS, 0.5, 4).z_m)
    assert not np.array_equal(generate_profile(PARAMS, 0.5, seed=5).z_m, kept.z_m)
