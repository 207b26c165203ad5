"""Eq. 8 (theta_M) and Eq. B.5 (I_M) by the moving box sum against a brute-force sum."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from railldv.config import load_config
from railldv.oracles.speckle import brute_force_intensity, brute_force_theta, brute_force_xi
from railldv.speckle import draw_pattern, simulate_speckle_diagnostics, speckle_geometry
from railldv.speckle.kernels import (
    _window_exact,
    detector_field,
    first_restart,
    phase_increments,
)

CASES = {
    "table-b1": {},
    # odd sizes: A m and A n not multiples of m, n; a detector narrower than a speckle
    "odd-grid": {"speckle.grid_along": 7, "speckle.grid_across": 5,
                 "speckle.detector_speckles": 1.37},
    "small-detector": {"speckle.grid_along": 9, "speckle.grid_across": 4,
                       "speckle.detector_speckles": 0.6, "speckle.reference_phase_rad": 0.8},
}


def wrapped_mod_pi(a):
    """a modulo pi, into [-pi/2, pi/2): theta_M of Eq. 8 is an arctan."""
    return (a + 0.5 * np.pi) % np.pi - 0.5 * np.pi


def fast_field(params, geometry, pattern, j0, n):
    sums = pattern.column_sums(geometry.detector_across_cells, params.reference_phase_rad)
    return detector_field(
        sums, pattern.first_column, geometry.grid_along, geometry.detector_along_cells, j0, n
    )


@pytest.mark.parametrize("case", CASES)
def test_theta_m_matches_brute_force_sum_over_speckles(case):
    params = load_config("vtrack", overrides=CASES[case] or None).speckle
    g = speckle_geometry(params, 2.0)
    j0, n = -3 * g.grid_along - 5, 8 * g.grid_along
    last = (j0 + n + g.detector_along_cells) // g.grid_along + 1
    first = first_restart(j0) // g.grid_along  # the sliding sum starts at an exact restart
    pattern = draw_pattern(params, g, first, last, seed=4, task=case)
    steps = np.arange(j0, j0 + n, max(1, g.grid_along // 25))
    field = fast_field(params, g, pattern, j0, n)[steps - j0]
    theta_fast = np.arctan2(field.imag, field.real)
    theta_ref = brute_force_theta(pattern, g, steps, params.reference_phase_rad)
    assert np.max(np.abs(wrapped_mod_pi(theta_fast - theta_ref))) < 1e-12
    # |I_M| (Eq. B.5) is the modulus of the same sum, with a_k in m^2
    i_ref = brute_force_intensity(pattern, g, steps)
    np.testing.assert_allclose(np.abs(field) * g.cell_area_m2, i_ref, rtol=1e-12)


def test_diagnostics_and_xi_match_brute_force():
    cfg = load_config("vtrack")
    d = simulate_speckle_diagnostics(cfg, 2.0, 2e-4, seed=7, task=1)
    g = d.geometry
    m = g.grid_along
    pattern = draw_pattern(
        cfg.speckle, g, d.step[0] // m - 2, (d.step[-1] + g.detector_along_cells) // m + 1,
        seed=7, task=1,
    )
    steps = d.step[::3]
    theta_ref = brute_force_theta(pattern, g, steps)
    assert np.all(np.abs(d.theta_m_rad) <= 0.5 * np.pi)
    assert np.max(np.abs(wrapped_mod_pi(d.theta_m_rad[::3] - theta_ref))) < 1e-12
    np.testing.assert_allclose(
        d.intensity_modulus[::3], brute_force_intensity(pattern, g, steps), rtol=1e-12
    )
    n = min(300, d.xi_raw_m_s.size)
    assert n > 200
    xi_ref = brute_force_xi(pattern, g, int(d.step[0]) - 1, n + 1, cfg.speckle.wavelength_m)
    scale = cfg.speckle.wavelength_m / (4 * np.pi) / g.step_s
    np.testing.assert_allclose(d.xi_raw_m_s[:n], xi_ref, rtol=0, atol=1e-11 * scale)
    # Eq. 10 with |Delta theta_M| < pi/2 (the pi/2 edge itself maps to -pi/2)
    delta = d.xi_raw_m_s / scale
    assert np.all(delta >= -0.5 * np.pi) and np.all(delta < 0.5 * np.pi)
    np.testing.assert_allclose(
        delta[1:], wrapped_mod_pi(np.diff(d.theta_m_rad)), rtol=0, atol=1e-11
    )


def test_long_pattern_keeps_precision():
    """No cumulative-sum drift: far along a long run the window equals its exact sum."""
    params = load_config("vtrack").speckle
    g = speckle_geometry(params, 2.0)
    m, d_m = g.grid_along, g.detector_along_cells
    n_steps = 3_000_000
    pattern = draw_pattern(params, g, -1, n_steps // m + 4, seed=1)
    sums = pattern.column_sums(g.detector_across_cells, 0.0)
    field = detector_field(sums, pattern.first_column, m, d_m, 0, n_steps)
    check = np.r_[np.arange(0, 300), np.arange(n_steps - 300, n_steps)]
    exact = np.array([_window_exact(sums, pattern.first_column, m, d_m, int(j)) for j in check])
    scale = np.abs(sums).sum() / sums.size * d_m
    assert np.max(np.abs(field[check] - exact)) < 1e-13 * scale
    # the phase increments without storing the field are the same numbers
    delta = phase_increments(sums, pattern.first_column, m, d_m, n_steps - 1000, 1000)
    ref = np.angle(field[n_steps - 999 :] * np.conj(field[n_steps - 1000 : -1]))
    np.testing.assert_allclose(delta, wrapped_mod_pi(ref), rtol=0, atol=1e-12)


def test_reference_phase_and_mean_intensity_do_not_change_xi():
    """theta_R shifts theta_M by a constant and <I_S> scales the field: xi is unchanged."""
    base = load_config("vtrack")
    d0 = simulate_speckle_diagnostics(base, 6.0, 2e-3, seed=3)
    other = base.with_overrides(
        {"speckle.reference_phase_rad": 1.1, "speckle.mean_intensity": 7.0}
    )
    d1 = simulate_speckle_diagnostics(other, 6.0, 2e-3, seed=3)
    scale = base.speckle.wavelength_m / (4 * np.pi) / d0.geometry.step_s
    np.testing.assert_allclose(d1.xi_raw_m_s, d0.xi_raw_m_s, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(d1.noise_m_s, d0.noise_m_s, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(
        wrapped_mod_pi(d1.theta_m_rad - d0.theta_m_rad - 1.1), 0.0, atol=1e-9
    )
    np.testing.assert_allclose(d1.intensity_modulus, np.sqrt(7.0) * d0.intensity_modulus,
                               rtol=1e-12)


@settings(max_examples=25, deadline=None)
@given(
    m=st.integers(1, 12),
    n=st.integers(1, 9),
    area=st.floats(0.3, 3.5),
    j0=st.integers(-400, 400),
    seed=st.integers(0, 2**16),
)
def test_box_sum_equals_brute_force_for_any_grid(m, n, area, j0, seed):
    """Property: for any grid, detector size and start, Eq. 8 and Eq. B.5 agree."""
    params = load_config(
        "vtrack",
        overrides={"speckle.grid_along": m, "speckle.grid_across": n,
                   "speckle.detector_speckles": area},
    ).speckle
    assume(round(area * m) >= 1 and round(area * n) >= 1)
    g = speckle_geometry(params, 3.0)
    n_steps = 3 * m + 5
    last = (j0 + n_steps + g.detector_along_cells) // m + 1
    pattern = draw_pattern(params, g, first_restart(j0) // m, last, seed=seed)
    field = fast_field(params, g, pattern, j0, n_steps)
    steps = np.arange(j0, j0 + n_steps)
    theta = np.arctan2(field.imag, field.real)
    ref = brute_force_theta(pattern, g, steps)
    assert np.max(np.abs(wrapped_mod_pi(theta - ref))) < 1e-12
    np.testing.assert_allclose(np.abs(field) * g.cell_area_m2,
                               brute_force_intensity(pattern, g, steps), rtol=1e-12)
