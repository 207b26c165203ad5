"""Exact static oracle for the dynamics tests (independent of the modal expansion)."""

from __future__ import annotations

import numpy as np

from railldv.config import RailLdvConfig


def beam_influence(x_m, a_m, length_m: float, ei: float) -> np.ndarray:
    """Deflection at x of a simply supported Euler-Bernoulli beam under a unit load at a.

    The closed form w = b x (l^2 - b^2 - x^2) / (6 EI l) for x <= a (b = l - a),
    mirrored for x > a; it does not depend on any modal expansion.
    """
    x, a = np.broadcast_arrays(np.asarray(x_m, float), np.asarray(a_m, float))
    b = length_m - a
    left = b * x * (length_m**2 - b**2 - x**2)
    xr = length_m - x
    right = a * xr * (length_m**2 - a**2 - xr**2)
    return np.where(x <= a, left, right) / (6.0 * ei * length_m)


def flexibility_static(config: RailLdvConfig, load_n: float, x_load_m: float):
    """Exact static support forces and sleeper displacements by the flexibility method.

    Each sleeper support is the rail pad and the sleeper pad in series,
    k_eq = k_r k_s / (k_r + k_s). Compatibility at the supports:
    R_i / k_eq + sum_j w(x_i; x_j) R_j = w(x_i; x_load) W.
    Returns (support forces R [N], sleeper displacements R / k_s [m]).
    """
    track, ei = config.track, config.rail.bending_stiffness_n_m2
    length = track.rail_length_m
    xs = (np.arange(track.n_sleepers) + 0.5) * track.sleeper_spacing_m
    k_r, k_s = track.rail_pad_stiffness_n_per_m, track.sleeper_pad_stiffness_n_per_m
    k_eq = k_r * k_s / (k_r + k_s)
    flex = beam_influence(xs[:, None], xs[None, :], length, ei)
    rhs = beam_influence(xs, x_load_m, length, ei) * load_n
    forces = np.linalg.solve(np.eye(xs.size) / k_eq + flex, rhs)
    return forces, forces / k_s
