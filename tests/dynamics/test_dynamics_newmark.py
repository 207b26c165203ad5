"""Newmark-beta: closed-form responses, the diagonalisation, and the three integrators agree."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import linalg

from railldv.config import load_config
from railldv.dynamics.kernels import MAX_CONTACT_ITERATIONS
from railldv.dynamics.newmark import diagonalise, newmark_affine
from railldv.dynamics.simulate import integrate_pass, prepare_pass
from railldv.errors import SimulationError
from railldv.oracles.dynamics import integrate_baseline_pass

# A two-DOF chain: masses 2 and 1 kg, springs 4000 and 1500 N/m.
M2 = np.diag([2.0, 1.0])
K2 = np.array([[5500.0, -1500.0], [-1500.0, 1500.0]])


def _run(a, b0, b1, y0, force, n):
    ys = [y0]
    for _ in range(n):
        ys.append(a @ ys[-1] + b0 @ force + b1 @ force)
    return np.array(ys)


def _modes():
    omega2, phi = linalg.eigh(K2, M2)  # mass-normalised: phi.T M phi = I
    return np.sqrt(omega2), phi


def test_undamped_response_is_the_exact_discrete_solution():
    """Average acceleration, undamped: u_n = sum_i phi_i q_i cos(n phi_i), tan(phi/2) = w dt/2."""
    omega, phi = _modes()
    dt = 2e-3
    a, b0, b1 = newmark_affine(M2, np.zeros((2, 2)), K2, dt, 0.5, 0.25)
    u0 = np.array([0.01, -0.02])
    n = np.arange(3001)
    y = _run(a, b0, b1, np.r_[u0, 0.0, 0.0], np.zeros(2), n[-1])
    q0 = phi.T @ M2 @ u0
    angle = 2 * np.arctan(omega * dt / 2)
    exact = (np.cos(np.outer(n, angle)) * q0) @ phi.T
    np.testing.assert_allclose(y[:, :2], exact, atol=1e-12 * np.abs(u0).max())
    # the trapezoidal rule conserves the energy of a linear undamped system exactly
    energy = 0.5 * np.einsum("ni,ij,nj->n", y[:, 2:], M2, y[:, 2:]) + 0.5 * np.einsum(
        "ni,ij,nj->n", y[:, :2], K2, y[:, :2])
    assert np.ptp(energy) / energy[0] < 1e-11


def _step_response(t, omega, zeta, phi, force):
    """Closed form: damped modal superposition of a suddenly applied constant force from rest."""
    f_modal = phi.T @ force
    wd = omega * np.sqrt(1 - zeta**2)
    decay = np.exp(-np.outer(t, zeta * omega))
    q = f_modal / omega**2 * (1 - decay * (np.cos(np.outer(t, wd))
                                           + zeta / np.sqrt(1 - zeta**2) * np.sin(np.outer(t, wd))))
    return q @ phi.T


@pytest.mark.parametrize(("gamma", "beta"), [(0.5, 0.25), (0.5, 1 / 6)])
def test_damped_forced_response_has_the_known_newmark_error(gamma, beta):
    """Step response of a damped 2-DOF system vs the closed form.

    With gamma = 1/2 Newmark has no amplitude error and a phase lag of
    (beta/2 - 1/24) (w dt)^2 w t per mode, so the error is second order and
    predictable: sum_i |phi_i| A_i(t) w_i t (w_i dt)^2 (beta/2 - 1/24).
    """
    omega, phi = _modes()
    # Rayleigh damping C = a M + b K: modal damping zeta_i = (a / w_i + b w_i) / 2
    alpha, beta_k = 2.0, 4e-4
    c = alpha * M2 + beta_k * K2
    zeta = 0.5 * (alpha / omega + beta_k * omega)
    force = np.array([0.0, 30.0])
    t_end = 0.5
    errors = []
    for dt in (1e-3, 5e-4, 2.5e-4):
        n = round(t_end / dt)
        # the step force acts from t = 0 (f_0 = f_n = force); start at rest
        a, b0, b1 = newmark_affine(M2, c, K2, dt, gamma, beta)
        y = _run(a, b0, b1, np.zeros(4), force, n)
        exact = _step_response(np.arange(n + 1) * dt, omega, zeta, phi, force)
        errors.append(np.max(np.abs(y[:, :2] - exact)) / np.max(np.abs(exact)))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 4.0, rtol=0.02)
    t = np.arange(0.0, t_end, 1e-4)
    amplitude = np.abs(phi.T @ force) / omega**2 * np.exp(-np.outer(t, zeta * omega))
    phase = np.outer(t, omega * (omega * 1e-3) ** 2 * (beta / 2 - 1 / 24))
    predicted = np.max((amplitude * phase) @ np.abs(phi.T))
    predicted /= np.max(np.abs(_step_response(t, omega, zeta, phi, force)))
    assert errors[0] == pytest.approx(predicted, rel=0.15)


def test_diagonalisation_with_real_and_complex_eigenvalues():
    """An overdamped and an underdamped oscillator: the weighted half-spectrum rebuilds A^n y."""
    m = np.diag([1.0, 1.0])
    k = np.diag([100.0, 400.0])
    c = np.diag([60.0, 2.0])  # zeta = 3 (real eigenvalues) and 0.05 (a conjugate pair)
    a, _, _ = newmark_affine(m, c, k, 0.01, 0.6, 0.3025)
    dg = diagonalise(a)
    assert sorted(dg.weights.tolist()) == [1.0, 1.0, 2.0]
    y0 = np.array([1.0, -0.5, 0.3, 2.0])
    xi = dg.inverse_rows @ y0
    for n in (1, 7, 50):
        rebuilt = (dg.vectors * dg.weights) @ (dg.eigenvalues**n * xi)
        np.testing.assert_allclose(rebuilt.real, np.linalg.matrix_power(a, n) @ y0,
                                   atol=1e-13)


def test_a_nearly_defective_step_matrix_is_refused():
    """Critical damping makes A defective: its diagonalisation would be inaccurate."""
    a, _, _ = newmark_affine(np.eye(1), np.array([[2.0]]), np.eye(1), 0.01, 0.5, 0.25)
    with pytest.raises(SimulationError, match="nearly defective"):
        diagonalise(a)


def _relative_difference(a, b, name):
    x, y = getattr(a, name), getattr(b, name)
    scale = np.nanmax(np.abs(y))
    assert np.array_equal(np.isnan(x), np.isnan(y)), name
    return np.nanmax(np.abs(x - y)) / scale


RESULT_FIELDS = ("contact_force", "wheel_displacement", "vehicle_displacement",
                 "rail_displacement_contact", "sleeper_displacement", "sleeper_velocity",
                 "rail_displacement", "ldv_velocity")


@pytest.mark.parametrize(("noise_dbw", "gamma", "beta"),
                         [(-120.0, 0.5, 0.25), (-85.0, 0.5, 0.25), (-120.0, 0.6, 0.3025)])
def test_fast_integrators_equal_the_numpy_baseline(noise_dbw, gamma, beta):
    """Full 52-DOF Table A1 model with scatter; at -85 dBW the wheel also loses contact;
    gamma = 0.6 is Newmark with numerical damping."""
    cfg = load_config("vtrack", {"simulation.x_end_m": 0.45,
                                 "irregularity.noise_power_dbw": noise_dbw,
                                 "simulation.newmark_gamma": gamma,
                                 "simulation.newmark_beta": beta})
    setup = prepare_pass(cfg, 20.0, seed=4)
    base = integrate_baseline_pass(setup)
    lost = np.mean(base.contact_force == 0)
    assert (lost > 0) == (noise_dbw > -100)
    for method in ("structured", "modal"):
        fast = integrate_pass(setup, method)
        for name in RESULT_FIELDS:
            assert _relative_difference(fast, base, name) < 1e-10, (method, name)  # measured 3e-12
        # the same steps are out of contact
        assert np.array_equal(fast.contact_force == 0, base.contact_force == 0)
        # every contact solve converged, in at least one Newton step (-1 would be a failure)
        assert 1 <= fast.max_contact_iterations <= MAX_CONTACT_ITERATIONS, method
