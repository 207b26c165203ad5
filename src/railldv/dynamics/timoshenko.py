"""Sine modes of a simply supported Timoshenko rail, as modal mass and stiffness.

For a pinned-pinned Timoshenko beam, w = W sin(k x), psi = Psi cos(k x) with k = h pi / l
solve the beam exactly. Per unit length (rho A = m_r):

    [[kGA k^2, -kGA k], [-kGA k, EI k^2 + kGA]] (W, Psi) = omega^2 diag(m_r, rho I) (W, Psi),

two branches per h; the lower one is the bending wave (the upper one starts at the
shear cut-off sqrt(kGA / (rho I)) / (2 pi), 5.1 kHz on UIC60 and 30 kHz on the V-Track
rail, above the band of interest, and is left out). The model keeps the Euler-Bernoulli
coordinates q_h with shapes sqrt(2/(m_r l)) sin(k x), so that the kernels and the
mode-shape recurrences are unchanged: the bending branch, mass-normalised
((l/2)(m_r W^2 + rho I Psi^2) = 1), is q_h = (W / s_0) eta_h with s_0 = sqrt(2/(m_r l)),
so its modal mass is mu_h = (s_0 / W)^2 and its modal stiffness mu_h omega_h^2. Rotary
inertia makes mu_h > 1 and shear lowers omega_h below the Euler-Bernoulli (k^2 sqrt(EI/m_r)).
"""

from __future__ import annotations

import math

import numpy as np

from railldv.config import RailParams


def bending_branch(rail: RailParams, wavenumber: np.ndarray):
    """(omega^2, W, Psi) of the bending branch at wavenumbers k [1/m], (l/2)-free normalisation.

    W and Psi are normalised so that m_r W^2 + rho I Psi^2 = 1.
    """
    k = np.asarray(wavenumber, dtype=float)
    ei, kga = rail.bending_stiffness_n_m2, rail.shear_stiffness_n
    m, ri = rail.mass_per_length_kg_per_m, rail.rotary_inertia_kg_m
    # det(K - omega^2 M) = 0: m ri w^4 - (m (EI k^2 + kGA) + ri kGA k^2) w^2 + kGA EI k^4 = 0
    b = m * (ei * k**2 + kga) + ri * kga * k**2
    c = kga * ei * k**4
    disc = np.sqrt(b * b - 4.0 * m * ri * c)
    omega2 = 2.0 * c / (b + disc)  # the smaller root, without cancellation
    # (kGA k^2 - omega^2 m) W = kGA k Psi
    w_amp = kga * k
    psi_amp = kga * k**2 - omega2 * m
    norm = np.sqrt(m * w_amp**2 + ri * psi_amp**2)
    return omega2, w_amp / norm, psi_amp / norm


def timoshenko_modal(rail: RailParams, length_m: float, n_modes: int):
    """(modal mass mu_h [-], modal stiffness mu_h omega_h^2 [1/s^2]) of the q_h coordinates."""
    k = np.arange(1, n_modes + 1) * math.pi / length_m
    omega2, w_amp, _ = bending_branch(rail, k)
    # mass-normalised over the beam: shape amplitude W sqrt(2/l); EB's is sqrt(2/(m_r l))
    mu = 1.0 / (rail.mass_per_length_kg_per_m * w_amp**2)
    return mu, mu * omega2


def timoshenko_pinned_pinned_hz(rail: RailParams, sleeper_spacing_m: float) -> float:
    """Bending-branch frequency at the pinned-pinned wavenumber pi / d_s [Hz]."""
    omega2, _, _ = bending_branch(rail, np.array([math.pi / sleeper_spacing_m]))
    return float(np.sqrt(omega2[0])) / (2.0 * math.pi)


def residual_flexibility(rail: RailParams, length_m: float, n_modes: int, x_m: np.ndarray,
                         x0_m: float) -> np.ndarray:
    """Static flexibility of the sine modes beyond ``n_modes`` between x and x_0 [m/N].

    Per mode the static flexibility of the free rail is (2/l) sin(k x) sin(k x_0) times
    1/(EI k^4) + 1/(kGA k^2); the shear part converges only as 1/n_m (a point load kinks a
    Timoshenko beam), so the truncated modes miss ~2 % of UIC60's point receptance at
    three modes per bay. The full sums are the simply supported beam's and the taut
    string's Green functions (closed forms); the kept modes are subtracted.
    """
    x = np.asarray(x_m, dtype=float)
    ei, kga, el = rail.bending_stiffness_n_m2, rail.shear_stiffness_n, length_m
    lo, hi = np.minimum(x, x0_m), np.maximum(x, x0_m)
    string = lo * (el - hi) / (el * kga)
    b = el - hi
    beam = b * lo * (el**2 - b**2 - lo**2) / (6.0 * ei * el)
    k = np.arange(1, n_modes + 1) * math.pi / el
    kept = (2.0 / el) * np.sin(np.outer(x, k)) * np.sin(k * x0_m) * (
        1.0 / (ei * k**4) + 1.0 / (kga * k**2))
    return string + beam - kept.sum(axis=1)


def contact_residual_flexibility(rail: RailParams, length_m: float, n_modes: int) -> float:
    """Interior value of :func:`residual_flexibility` at x = x_0 (sin^2 averages 1/2) [m/N].

    (1/l) sum_{h > n_m} [1/(EI k_h^4) + 1/(kGA k_h^2)], by the sums of 1/h^2 and 1/h^4.
    """
    h = np.arange(1, n_modes + 1, dtype=float)
    tail2 = math.pi**2 / 6.0 - float(np.sum(1.0 / h**2))
    tail4 = math.pi**4 / 90.0 - float(np.sum(1.0 / h**4))
    scale = length_m / math.pi**2
    return (scale * tail2 / rail.shear_stiffness_n
            + scale**2 * length_m / rail.bending_stiffness_n_m2 * tail4)
