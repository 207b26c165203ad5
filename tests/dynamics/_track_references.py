"""Independent track references for the receptance tests (no modal expansion).

- the continuous two-layer Euler-Bernoulli track (textbook closed form: a beam on
  a pad layer, a distributed sleeper mass and a ballast layer, all smeared over d_s);
- a discretely supported rail of exact beam elements (the dynamic stiffness of an
  Euler-Bernoulli or a Timoshenko segment) with the supports' exact dynamic stiffness at
  every sleeper; over hundreds of bays it stands for the infinite rail (its ends'
  reflections are damped out).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm, solve_banded


def continuous_receptance(config, f_hz):
    """Point receptance 1 / (8 EI beta^3) of an infinite beam on a two-layer foundation.

    EI w'''' - m_r omega^2 w + k_f w = F delta(x), with the foundation per length
    k_f = k_p (k_b - omega^2 m_s) / (k_p + k_b - omega^2 m_s), k_p = (k_r + i omega c_r)/d_s,
    k_b = (k_s + i omega c_s)/d_s, m_s -> m_s/d_s; beta^4 = (k_f - m_r omega^2) / (4 EI),
    the principal root (|arg beta| < pi/4: the waves decay away from the load).
    """
    r, t = config.rail, config.track
    ei, m = r.bending_stiffness_n_m2, r.mass_per_length_kg_per_m
    w = 2 * np.pi * np.asarray(f_hz)
    ds = t.sleeper_spacing_m
    kp = (t.rail_pad_stiffness_n_per_m + 1j * w * t.rail_pad_damping_n_s_per_m) / ds
    kb = (t.sleeper_pad_stiffness_n_per_m + 1j * w * t.sleeper_pad_damping_n_s_per_m) / ds
    ms = t.sleeper_mass_kg / ds
    kf = kp * (kb - w**2 * ms) / (kp + kb - w**2 * ms)
    beta = ((kf - m * w**2) / (4 * ei)) ** 0.25
    return 1.0 / (8 * ei * beta**3)


def beam_element(ei, m, length, omega):
    """Exact dynamic stiffness of an Euler-Bernoulli segment on (w1, theta1, w2, theta2)."""
    k = (m * omega**2 / ei) ** 0.25

    def at(x):
        c, s, ch, sh = math.cos(k * x), math.sin(k * x), math.cosh(k * x), math.sinh(k * x)
        return (np.array([c, s, ch, sh]), k * np.array([-s, c, sh, ch]),
                k**2 * np.array([-c, -s, ch, sh]), k**3 * np.array([s, -c, sh, ch]))

    a, b = at(0.0), at(length)
    disp = np.array([a[0], a[1], b[0], b[1]])
    force = ei * np.array([a[3], -a[2], -b[3], b[2]])
    return force @ np.linalg.inv(disp)


def timoshenko_element(ei, m, kga, rho_i, length, omega):
    """Exact dynamic stiffness of a Timoshenko segment on (w1, psi1, w2, psi2).

    The state y = (w, psi, M, Q), M = EI psi', Q = kGA (w' - psi), obeys y' = A y
    (Q' = -m omega^2 w, M' = -Q - rho I omega^2 psi, the harmonic Timoshenko equations),
    so y(L) = expm(A L) y(0); the end forces follow from the end displacements through
    the transfer matrix's blocks. Nodal (force, moment) are -(Q, M) at the left end and
    +(Q, M) at the right (the Euler-Bernoulli element's convention: checked in the tests).
    """
    a = np.zeros((4, 4), complex)
    a[0, 1], a[0, 3] = 1.0, 1.0 / kga
    a[1, 2] = 1.0 / ei
    a[2, 1], a[2, 3] = -rho_i * omega**2, -1.0
    a[3, 0] = -m * omega**2
    t = expm(a * length)
    t11, t12, t21, t22 = t[:2, :2], t[:2, 2:], t[2:, :2], t[2:, 2:]
    inv12 = np.linalg.inv(t12)
    left = np.hstack([-inv12 @ t11, inv12])  # (M, Q) at x = 0
    right = np.hstack([t21 - t22 @ inv12 @ t11, t22 @ inv12])  # (M, Q) at x = L
    return np.vstack([-left[::-1], right[::-1]])


def rail_element(rail, length, omega):
    """The exact element of the configured beam theory."""
    ei, m = rail.bending_stiffness_n_m2, rail.mass_per_length_kg_per_m
    if rail.beam_theory == "timoshenko":
        kga = rail.shear_coefficient * rail.shear_modulus_pa * m / rail.density_kg_per_m3
        rho_i = rail.density_kg_per_m3 * rail.second_moment_of_area_m4
        return timoshenko_element(ei, m, kga, rho_i, length, omega)
    return beam_element(ei, m, length, omega)


def discrete_rail_receptance(config, f_hz, n_bays, load_half_bays, response_half_bays):
    """Receptance of a pinned rail over ``n_bays`` (odd) sleepers, nodes every d_s / 2.

    Positions are in half bays from the middle sleeper (0: on it, 1: the next mid-bay).
    The rail's elements follow ``config.rail.beam_theory``.
    """
    r, t = config.rail, config.track
    ds = t.sleeper_spacing_m
    n_nodes = 2 * n_bays + 1  # node j at x = j d_s / 2: sleepers at odd j
    n_dof = 2 * n_nodes
    centre = n_bays
    out = np.empty((len(f_hz), len(response_half_bays)), complex)
    for i, f in enumerate(f_hz):
        omega = 2 * np.pi * f
        ke = rail_element(r, ds / 2, omega)
        kr = t.rail_pad_stiffness_n_per_m + 1j * omega * t.rail_pad_damping_n_s_per_m
        below = (t.sleeper_pad_stiffness_n_per_m + 1j * omega * t.sleeper_pad_damping_n_s_per_m
                 - omega**2 * t.sleeper_mass_kg)
        k_support = kr * below / (kr + below)
        band = np.zeros((7, n_dof), complex)  # banded storage, 3 diagonals each side
        starts = 2 * np.arange(n_nodes - 1)  # every element is the same: add ke at each
        for a in range(4):
            for b in range(4):
                np.add.at(band[3 + a - b], starts + b, ke[a, b])
        band[3, 2 * np.arange(1, n_nodes, 2)] += k_support
        for j in (0, n_nodes - 1):  # pinned ends: w = 0
            d = 2 * j
            for c in range(max(0, d - 3), min(n_dof, d + 4)):
                band[3 + d - c, c] = 0.0
                band[3 + c - d, d] = 0.0
            band[3, d] = 1.0
        rhs = np.zeros(n_dof, complex)
        rhs[2 * (centre + load_half_bays)] = 1.0
        u = solve_banded((3, 3), band, rhs)
        out[i] = u[2 * (centre + np.asarray(response_half_bays))]
    return out


def continuous_timoshenko_receptance(config, f_hz):
    """Point receptance of an infinite Timoshenko beam on the two-layer foundation.

    kGA (w'' - psi') + m_r omega^2 w - k_f w = -F delta(x), EI psi'' + kGA (w' - psi)
    + rho I omega^2 psi = 0. In wavenumber, w~ = F N(k^2) / P(k^2) with
    N(s) = EI s + kGA - rho I omega^2 and P(s) = a s^2 + b s + c,
    a = kGA EI, b = (k_f - m_r omega^2) EI - kGA rho I omega^2,
    c = (k_f - m_r omega^2)(kGA - rho I omega^2). By partial fractions over the roots
    s_1, s_2 of P and the integral of 1 / (k^2 - s) over the real line, i pi / sqrt(s)
    (Im sqrt(s) > 0): w(0) = (i F / 2) sum_j N(s_j) / (P'(s_j) sqrt(s_j)).
    """
    r, t = config.rail, config.track
    ei, m = r.bending_stiffness_n_m2, r.mass_per_length_kg_per_m
    kga = r.shear_coefficient * r.shear_modulus_pa * m / r.density_kg_per_m3
    ri = r.density_kg_per_m3 * r.second_moment_of_area_m4
    out = []
    for f in np.atleast_1d(f_hz):
        w = 2 * np.pi * f
        ds = t.sleeper_spacing_m
        kp = (t.rail_pad_stiffness_n_per_m + 1j * w * t.rail_pad_damping_n_s_per_m) / ds
        kb = (t.sleeper_pad_stiffness_n_per_m + 1j * w * t.sleeper_pad_damping_n_s_per_m) / ds
        ms = t.sleeper_mass_kg / ds
        kf = kp * (kb - w**2 * ms) / (kp + kb - w**2 * ms)
        q = kf - m * w**2
        a, b, c = kga * ei, q * ei - kga * ri * w**2, q * (kga - ri * w**2)
        total = 0.0
        for s in np.roots([a, b, c]):
            root = np.sqrt(s + 0j)
            root = root if root.imag > 0 else -root
            total += (ei * s + kga - ri * w**2) / ((2 * a * s + b) * root)
        out.append(0.5j * total)
    return np.array(out)


def timoshenko_frequency_hz(rail, wavenumber):
    """Lower root of the Timoshenko frequency equation at wavenumber k (textbook form).

    With r^2 = I / A (radius of gyration) and e = E / (kappa G):
    omega^4 (r^2 rho / (kappa G)) - omega^2 (1 + k^2 r^2 (1 + e)) + (E I / (rho A)) k^4 = 0
    (divided by rho A), written independently of railldv's 2 x 2 form.
    """
    area = rail.mass_per_length_kg_per_m / rail.density_kg_per_m3
    r2 = rail.second_moment_of_area_m4 / area
    rho, e_mod = rail.density_kg_per_m3, rail.elastic_modulus_pa
    kg = rail.shear_coefficient * rail.shear_modulus_pa
    qa = r2 * rho / kg
    qb = -(1 + wavenumber**2 * r2 * (1 + e_mod / kg))
    qc = e_mod * r2 / rho * wavenumber**4
    omega2 = (-qb - math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    return math.sqrt(omega2) / (2 * math.pi)
