"""The model against closed forms computed here from Table A1, not from railldv.

- the quarter vehicle's damping ratio and frequency (suspension c_v, k_v on m_v and m_w),
  from the model's M, C, K and from a free decay through the production Newmark step;
- the rail irregularity's variance: the paper's PSD (white noise of power P_r per sample
  at the reference spacing lambda_stop / 2, through the Butterworth of lambda_pass,
  lambda_stop, h_stop) integrated numerically here, against a generated profile, within a
  statistical tolerance derived from the sample size.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from railldv.config import load_config
from railldv.dynamics.irregularity import generate_profile
from railldv.dynamics.model import assemble_vehicle
from railldv.dynamics.solver import build_vehicle_operator


def _a1(table_a1, symbol: str) -> float:
    return float(table_a1.set_index("symbol").loc[symbol, "value"])


def _zeta_and_omega(s: complex) -> tuple[float, float]:
    """Damping ratio and undamped natural frequency of a continuous pole s."""
    return -s.real / abs(s), abs(s)


def test_vehicle_matrices_have_the_table_a1_damping_ratios(table_a1):
    m_v, m_w = _a1(table_a1, "m_v"), _a1(table_a1, "m_w")
    k_v, c_v = _a1(table_a1, "k_v"), _a1(table_a1, "c_v")
    veh = assemble_vehicle(load_config("vtrack").vehicle)
    # body on its suspension, wheel held: zeta = c / (2 sqrt(k m_v)) = 0.0147
    m, c, k = veh.mass[0, 0], veh.damping[0, 0], veh.stiffness[0, 0]
    s = np.roots([m, c, k])[0]
    zeta, omega = _zeta_and_omega(s)
    assert zeta == pytest.approx(c_v / (2 * math.sqrt(k_v * m_v)), rel=1e-12)
    assert omega == pytest.approx(math.sqrt(k_v / m_v), rel=1e-12)
    # the free vehicle (out of contact): a rigid-body pair and the relative mode of the
    # reduced mass mu = m_v m_w / (m_v + m_w)
    n = 2
    state = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-np.linalg.solve(veh.mass, veh.stiffness),
                       -np.linalg.solve(veh.mass, veh.damping)]])
    poles = np.linalg.eigvals(state)
    assert np.sum(np.abs(poles) < 1e-6) == 2
    s = poles[np.argmax(poles.imag)]
    mu = m_v * m_w / (m_v + m_w)
    zeta, omega = _zeta_and_omega(s)
    assert zeta == pytest.approx(c_v / (2 * math.sqrt(k_v * mu)), rel=1e-12)
    assert omega == pytest.approx(math.sqrt(k_v / mu), rel=1e-12)


def test_free_decay_of_the_vehicle_through_the_production_step(table_a1):
    """Log decrement of z_v - z_w after a release, stepped by the solver's own operator."""
    m_v, m_w = _a1(table_a1, "m_v"), _a1(table_a1, "m_w")
    k_v, c_v = _a1(table_a1, "k_v"), _a1(table_a1, "c_v")
    dt, gamma, beta = _a1(table_a1, "dt"), _a1(table_a1, "gamma"), _a1(table_a1, "beta")
    mu = m_v * m_w / (m_v + m_w)
    zeta = c_v / (2 * math.sqrt(k_v * mu))  # 0.0221
    omega_d = math.sqrt(k_v / mu) * math.sqrt(1 - zeta**2)
    op = build_vehicle_operator(assemble_vehicle(load_config("vtrack").vehicle), dt, gamma, beta)
    period = 2 * math.pi / omega_d
    n_steps = int(6 * period / dt)
    y = np.array([1e-3, 0.0, 0.0, 0.0])  # body 1 mm above its static place, at rest
    rel = np.empty(n_steps)
    for j in range(n_steps):  # no external force: y_{n+1} = A y_n
        rel[j] = y[0] - y[1]
        y = op.a @ y
    peaks = np.flatnonzero((rel[1:-1] > rel[:-2]) & (rel[1:-1] >= rel[2:])) + 1
    peaks = np.r_[0, peaks]
    assert peaks.size >= 5
    # log decrement over four periods
    delta = math.log(rel[peaks[0]] / rel[peaks[4]]) / 4
    assert delta / math.sqrt(4 * math.pi**2 + delta**2) == pytest.approx(zeta, rel=2e-3)
    assert (peaks[4] - peaks[0]) * dt / 4 == pytest.approx(period, abs=1.5 * dt)
    # momentum is conserved (no external force): m_v v_v + m_w v_w stays 0
    assert abs(m_v * y[2] + m_w * y[3]) < 1e-8 * m_v * abs(y[2])  # round-off over 37k steps


# --- rail irregularity ----------------------------------------------------------------


def _butterworth_gain2(k, order, k_stop, h_stop_db, fs):
    """|H(k)|^2 of the bilinear Butterworth low-pass whose loss at k_stop is exactly h_stop."""
    ratio = np.tan(np.pi * k / fs) / math.tan(math.pi * k_stop / fs)
    return 1.0 / (1.0 + (10 ** (h_stop_db / 10) - 1) * ratio ** (2 * order))


def _smallest_order(k_pass, k_stop, ripple_db, h_stop_db, fs):
    """Smallest order meeting h_stop at k_stop and losing <= ripple at k_pass."""
    for order in range(1, 30):
        if -10 * math.log10(_butterworth_gain2(k_pass, order, k_stop, h_stop_db, fs)) <= ripple_db:
            return order
    raise AssertionError("no order found")


def test_profile_variance_is_the_paper_psd_integrated_over_the_band(table_a1):
    """var(z_e) = int_0^{k_N} 2 P_r Delta_ref |H(k)|^2 dk, Delta_ref = lambda_stop / 2."""
    p_r = 10 ** (_a1(table_a1, "P_r") / 10)  # m^2 per sample at the reference spacing
    lam_pass, lam_stop = _a1(table_a1, "lambda_pass"), _a1(table_a1, "lambda_stop")
    h_stop = _a1(table_a1, "h_stop")
    params = load_config("vtrack").irregularity
    assert params.passband_ripple_db == 1.0  # railldv's allowed passband loss (models.md)
    fs = 1 / params.grid_spacing_m  # the numerical grid only sets the band's upper end
    order = _smallest_order(1 / lam_pass, 1 / lam_stop, 1.0, h_stop, fs)
    assert order == 3

    def psd(k):  # one-sided [m^2 / (1/m)]
        return 2 * p_r * (lam_stop / 2) * _butterworth_gain2(k, order, 1 / lam_stop, h_stop, fs)

    k_n = fs / 2
    expected, _ = integrate.quad(psd, 0, k_n, points=[1 / lam_pass, 1 / lam_stop], limit=200)
    # the standard error of the sample variance of a Gaussian process:
    # var(s^2) = (2 / N) sum_tau R(tau)^2, sum_tau R(tau)^2 = (fs / 2) int_0^{k_N} PSD^2 dk
    sum_r2, _ = integrate.quad(lambda k: psd(k) ** 2, 0, k_n,
                               points=[1 / lam_pass, 1 / lam_stop], limit=200)
    sum_r2 *= fs / 2  # sum over all lags of R(tau)^2
    length_m = 20.0
    profile = generate_profile(params, length_m, seed=3).z_m
    n = profile.size
    std_error = math.sqrt(2 * sum_r2 / n)
    assert std_error / expected < 0.02  # the test resolves much less than +3 dB
    got = np.mean(profile**2)  # zero-mean process
    assert abs(got - expected) < 5 * std_error, (got, expected, std_error)
    # and the level: 0.37 um RMS for vtrack
    assert math.sqrt(expected) == pytest.approx(0.366e-6, rel=0.01)
