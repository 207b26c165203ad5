"""The model's matrices against closed forms: free rail modes, statics, supports."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import integrate, linalg

from railldv.config import GRAVITY_M_S2, load_config
from railldv.dynamics.model import (
    SUPPORT_FIELDS,
    Supports,
    assemble_track,
    assemble_vehicle,
    draw_supports,
    mode_shapes,
    sleeper_positions,
    static_equilibrium,
)
from railldv.oracles.dynamics import flexibility_static


def test_unsupported_rail_frequencies_are_the_euler_bernoulli_ones():
    cfg = load_config("vtrack")
    zero = Supports(*(np.zeros(cfg.track.n_sleepers) for _ in SUPPORT_FIELDS))
    model = assemble_track(cfg.rail, cfg.track, zero)
    nm = cfg.rail.n_modes
    # generalised eigenproblem of the rail block (M = I for mass-normalised modes)
    omega2 = linalg.eigh(model.stiffness[:nm, :nm], model.mass[:nm, :nm], eigvals_only=True)
    h = np.arange(1, nm + 1)
    length = cfg.track.rail_length_m
    expected = (h * np.pi / length) ** 2 * np.sqrt(
        cfg.rail.bending_stiffness_n_m2 / cfg.rail.mass_per_length_kg_per_m
    )
    np.testing.assert_allclose(np.sqrt(omega2), expected, rtol=1e-12)


def test_mode_shapes_are_mass_orthonormal():
    cfg = load_config("vtrack")
    length, m_r = cfg.track.rail_length_m, cfg.rail.mass_per_length_kg_per_m
    x = np.linspace(0.0, length, 20001)
    z = mode_shapes(x, 6, length, m_r)
    gram = integrate.simpson(m_r * z[:, :, None] * z[:, None, :], x=x, axis=0)
    np.testing.assert_allclose(gram, np.eye(6), atol=1e-9)


def test_sleepers_sit_at_half_spacings_and_the_middle_one_is_twelve():
    cfg = load_config("vtrack")
    xs = sleeper_positions(cfg.track)
    assert xs[0] == pytest.approx(0.5 * 0.1258)
    assert xs[12] == pytest.approx(cfg.track.rail_length_m / 2)
    model = assemble_track(cfg.rail, cfg.track, Supports.nominal(cfg.track))
    assert model.n_dof == 50  # + 2 vehicle DOFs = 52 for Table A1


def test_static_deflection_converges_to_the_flexibility_solution(smooth_nominal):
    """The Ritz static solution converges with n_m to the exact beam-on-discrete-supports one."""
    cfg = smooth_nominal
    load = cfg.vehicle.static_load_n
    x_load = sleeper_positions(cfg.track)[12]
    _, exact = flexibility_static(cfg, load, x_load)
    errors = []
    for nm in (25, 50, 100, 200):
        model = assemble_track(cfg.rail, cfg.track, Supports.nominal(cfg.track), n_modes=nm)
        u = model.static_deflection(load, x_load)
        errors.append(np.max(np.abs(u[nm:] - exact)) / np.max(exact))
    assert all(later < earlier / 4 for earlier, later in itertools.pairwise(errors))
    assert errors[0] < 0.02  # Table A1's 25 modes: measured 0.9 %
    assert errors[-1] < 1e-4


def test_static_equilibrium_hertz_and_suspension():
    cfg = load_config("vtrack", {"vehicle.static_preload_n": 150.0})
    track = assemble_track(cfg.rail, cfg.track, draw_supports(cfg.track, seed=3))
    vehicle = assemble_vehicle(cfg.vehicle)
    x0, z_e = 0.7, 2.0e-7
    state = static_equilibrium(track, vehicle, x0, z_e)
    load = (50.0 + 40.0) * GRAVITY_M_S2 + 150.0
    assert state.contact_force_n == pytest.approx(load)
    # the track carries W at x0 exactly
    np.testing.assert_allclose(track.stiffness @ state.track_displacement,
                               track.load_vector(x0) * load, atol=1e-9 * load)
    g = 4.57 * 0.065**-0.149 * 1e-8
    z_v, z_w = state.vehicle_displacement
    z_r = track.shapes(np.array([x0]))[0] @ state.track_displacement[: track.n_modes]
    assert z_w - z_r - z_e == pytest.approx(g * load ** (2 / 3), rel=1e-12)
    assert (z_v - z_w) * 230e3 == pytest.approx(50.0 * GRAVITY_M_S2 + 150.0, rel=1e-12)


def test_support_scatter_statistics_and_keying():
    cfg = load_config("vtrack", {"track.n_sleepers": 4000, "track.support_scatter": 0.05})
    a = draw_supports(cfg.track, seed=11)
    b = draw_supports(cfg.track, seed=11)
    c = draw_supports(cfg.track, seed=12)
    for name in SUPPORT_FIELDS:
        nominal = getattr(cfg.track, name)
        values = getattr(a, name)
        assert np.array_equal(values, getattr(b, name))
        assert not np.array_equal(values, getattr(c, name))
        # mean within 4 standard errors, relative std 0.05 within 5 %
        assert abs(values.mean() / nominal - 1) < 4 * 0.05 / np.sqrt(values.size)
        assert values.std(ddof=1) / nominal == pytest.approx(0.05, rel=0.05)
    # the four parameters are drawn independently
    corr = np.corrcoef(np.vstack([getattr(a, n) for n in SUPPORT_FIELDS]))
    assert np.max(np.abs(corr - np.eye(4))) < 0.08


def test_zero_scatter_is_nominal_and_large_scatter_stays_positive():
    cfg = load_config("vtrack", {"track.support_scatter": 0.0})
    sup = draw_supports(cfg.track, seed=5)
    for name in SUPPORT_FIELDS:
        assert np.all(getattr(sup, name) == getattr(cfg.track, name))
    wide = load_config("vtrack", {"track.support_scatter": 0.3, "track.n_sleepers": 5000})
    sup = draw_supports(wide.track, seed=5)
    for name in SUPPORT_FIELDS:
        assert np.min(getattr(sup, name)) >= 0.01 * getattr(wide.track, name)


def test_supports_come_from_the_keyed_support_generator():
    from railldv.rng import generator

    cfg = load_config("vtrack")
    sup = draw_supports(cfg.track, seed=8)
    draws = generator(8, "support").standard_normal((4, cfg.track.n_sleepers))
    for row, name in enumerate(SUPPORT_FIELDS):
        nominal = getattr(cfg.track, name)
        np.testing.assert_allclose(getattr(sup, name), nominal * (1 + 0.05 * draws[row]),
                                   rtol=1e-15)
