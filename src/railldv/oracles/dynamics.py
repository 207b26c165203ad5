"""Dynamics oracles: the straightforward reference integrator and the exact static solution.

The integrator: NumPy per step, physical coordinates.
The whole system (z_v, z_w, rail modes, sleepers) in one set of matrices, the
textbook displacement form of Newmark-beta with the effective stiffness
K_eff = K + a0 M + a1 C inverted once, and a Python loop over steps. It shares
nothing with the fast path except the model matrices, so agreement between the
two checks the fast algebra. It is the bench baseline and the tests' reference.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from railldv.config import RailLdvConfig
from railldv.dynamics.model import StaticState, TrackModel, VehicleModel
from railldv.dynamics.solver import Integration, empty_integration, record_initial


def _contact_force(compression_free: float, compliance: float, g: float) -> float:
    """Solve F = ((d - s F)/G)^1.5 by bisection-safeguarded Newton in F (plain Python)."""
    if compression_free <= 0.0:
        return 0.0
    lo, hi = 0.0, (compression_free / g) ** 1.5  # F(0) - h(d) < 0 < F(hi) - h(d - s hi)
    f = hi
    for _ in range(200):
        delta = compression_free - compliance * f
        h = (delta / g) ** 1.5 if delta > 0 else 0.0
        resid = f - h
        if resid > 0:
            hi = f
        else:
            lo = f
        dh = 1.5 * math.sqrt(delta / g) / g * compliance if delta > 0 else 0.0
        newton = f - resid / (1.0 + dh)
        f_next = newton if lo < newton < hi else 0.5 * (lo + hi)
        if abs(f_next - f) <= 1e-15 * max(f, 1e-300):
            return f_next
        f = f_next
    return f


def integrate_baseline(
    track: TrackModel,
    vehicle: VehicleModel,
    static: StaticState,
    x_contact: np.ndarray,
    irregularity: np.ndarray,
    recorded: np.ndarray,
    ldv_sleeper: np.ndarray,
    dt: float,
    gamma: float,
    beta: float,
) -> Integration:
    """Same contract as :func:`railldv.dynamics.solver.integrate` (plus dt, gamma, beta).

    Incremental displacement form: K_eff du = f_{n+1} - K u_n + M (a2 v_n + a3 a_n)
    + C (a4 v_n + a5 a_n), then a_{n+1} = a0 du - a2 v_n - a3 a_n and
    v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1}).
    """
    nm = track.n_modes
    n = 2 + track.n_dof
    m, c, k = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    m[:2, :2], c[:2, :2], k[:2, :2] = vehicle.mass, vehicle.damping, vehicle.stiffness
    m[2:, 2:], c[2:, 2:], k[2:, 2:] = track.mass, track.damping, track.stiffness
    gravity = np.zeros(n)
    gravity[:2] = vehicle.gravity_force
    a0, a1 = 1.0 / (beta * dt * dt), gamma / (beta * dt)
    a2, a3 = 1.0 / (beta * dt), 1.0 / (2.0 * beta) - 1.0
    a4, a5 = gamma / beta - 1.0, dt / 2.0 * (gamma / beta - 2.0)
    k_eff_inv = np.linalg.inv(k + a0 * m + a1 * c)
    g = vehicle.hertz_coefficient
    residual = track.contact_residual_m_per_n  # quasi-static, in series with the contact
    sleepers = 2 + nm + np.asarray(recorded)
    rail_rows = track.sleeper_shapes[recorded]

    def load(x: float) -> np.ndarray:
        # generalised force of a unit contact force: up on the wheel, down on the rail
        b = np.zeros(n)
        b[1] = -1.0
        b[2 : 2 + nm] = track.shapes(np.array([x]))[0]
        return b

    out = empty_integration(x_contact.size, recorded.size)
    record_initial(out, track, static, float(x_contact[0]), recorded, int(ldv_sleeper[0]))
    u = np.concatenate([static.vehicle_displacement, static.track_displacement])
    v = np.zeros(n)
    acc = np.linalg.solve(m, gravity + load(x_contact[0]) * static.contact_force_n - k @ u)
    for i in range(1, x_contact.size):
        b = load(x_contact[i])
        rhs = gravity - k @ u + m @ (a2 * v + a3 * acc) + c @ (a4 * v + a5 * acc)
        du_free = k_eff_inv @ rhs
        unit = k_eff_inv @ b
        compression_free = -(b @ (u + du_free)) - irregularity[i]
        f = _contact_force(compression_free, float(b @ unit) + residual, g)
        du = du_free + unit * f
        acc_new = a0 * du - a2 * v - a3 * acc
        v = v + dt * ((1.0 - gamma) * acc + gamma * acc_new)
        u, acc = u + du, acc_new
        out.contact_force[i] = f
        out.vehicle_displacement[i], out.wheel_displacement[i] = u[0], u[1]
        out.rail_displacement_contact[i] = b[2 : 2 + nm] @ u[2 : 2 + nm] + residual * f
        out.sleeper_displacement[i] = u[sleepers]
        out.sleeper_velocity[i] = v[sleepers]
        out.rail_displacement[i] = rail_rows @ u[2 : 2 + nm]
        spot = ldv_sleeper[i]
        out.ldv_velocity[i] = v[2 + nm + spot] if spot >= 0 else np.nan
    return out


def integrate_baseline_pass(setup: Any, progress: Any = None) -> Integration:
    """Integrate a :class:`~railldv.dynamics.simulate.PassSetup` with the NumPy baseline."""
    sim = setup.config.simulation
    args = (setup.static, setup.x_contact, setup.irregularity, setup.recorded, setup.ldv_sleeper)
    result = integrate_baseline(setup.track, setup.vehicle, *args, sim.time_step_s,
                                sim.newmark_gamma, sim.newmark_beta)
    if progress is not None:
        progress(setup.x_contact.size - 1, setup.x_contact.size - 1)
    return result


# Exact static oracle, independent of the modal expansion.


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


def flexibility_static_supports(config: RailLdvConfig, supports: Any, load_n: float,
                                x_load_m: float):
    """Exact static support forces and sleeper displacements, per-sleeper and voided supports.

    As :func:`flexibility_static` with each sleeper's own k_r, k_s in series
    (k_eq,i). A voided sleeper (gap g_i) transmits no force until the rail above it has
    come down by g_i: R_i = k_eq,i (w_i - g_i) if w_i > g_i, else 0 (rail pad and the
    closing ballast in series; the hanging sleeper itself carries nothing). Solved by
    enumeration-free active set on the flexibility equations: iterate
    R_A / k_eq + F_AA R_A = w_load,A - g_A over the closed set A until it is consistent.
    Returns (support forces R [N], sleeper displacements [m]): a closed sleeper sits at
    g + R / k_s, an open one hangs from the rail (pad unloaded: it moves with it).
    """
    track, ei = config.track, config.rail.bending_stiffness_n_m2
    length = track.rail_length_m
    xs = (np.arange(track.n_sleepers) + 0.5) * track.sleeper_spacing_m
    k_r = np.asarray(supports.rail_pad_stiffness_n_per_m, float)
    k_s = np.asarray(supports.sleeper_pad_stiffness_n_per_m, float)
    gap = (np.full(xs.size, np.nan) if supports.support_gap_m is None
           else np.asarray(supports.support_gap_m, float))
    uni = np.isfinite(gap)
    g = np.where(uni, gap, 0.0)
    k_eq = k_r * k_s / (k_r + k_s)
    flex = beam_influence(xs[:, None], xs[None, :], length, ei)
    w_load = beam_influence(xs, x_load_m, length, ei) * load_n
    active = ~uni
    for _ in range(4 * xs.size):
        a = np.flatnonzero(active)
        forces = np.zeros(xs.size)
        forces[a] = np.linalg.solve(np.diag(1.0 / k_eq[a]) + flex[np.ix_(a, a)],
                                    w_load[a] - g[a])
        rail = w_load - flex @ forces
        now = ~uni | (rail > g)
        if np.array_equal(now, active):
            break
        active = now
    else:
        raise RuntimeError("the active set did not settle")
    sleeper = np.where(active, g + forces / k_s, rail)
    return forces, sleeper
