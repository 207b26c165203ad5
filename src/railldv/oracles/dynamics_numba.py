"""The bench's straightforward numba baseline: the NumPy reference integrator, compiled.

The same equations as :func:`railldv.oracles.dynamics.integrate_baseline` (the whole
system in one set of dense matrices, the displacement form of Newmark-beta with K_eff
inverted once, the implicit Hertz contact per step), written the obvious way in numba:
per step the dense products K u, M (a2 v + a3 a), C (a4 v + a5 a), K_eff^-1 rhs and
K_eff^-1 b, the load vector's sines, and the same outputs. A voided (unilateral) sleeper
support is the same explicit force as in the production kernel: evaluated at the Newmark
predictor, k_s (z~ - g) + c_s dz~/dt while z~ > g and positive, applied at n+1. It uses
none of the track's structure; ``railldv bench dynamics`` times the production
integrator against it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from railldv.dynamics.kernels import _FAST, solve_contact
from railldv.dynamics.solver import Integration, empty_integration, record_initial


# fastmath as the production kernels have it (reassociated sums vectorise), so that the
# ratio measures the structure, not compiler flags
@njit(cache=True, fastmath=_FAST)
def _dense_newmark(k_eff_inv, m, c, k, gravity, coef, x_contact, irregularity, n_modes,
                   length, scale, g, residual, u, v, acc, sleepers, rail_rows, ldv_sleeper,
                   force, z_v, z_w, z_r, out_disp, out_vel, out_rail, ldv_vel,
                   void_rows, void_k, void_c, void_gap):
    n = u.size
    pred_u, pred_v = coef[7], coef[8]
    dt, gamma, a0, a2, a3, a4, a5 = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6]
    b = np.zeros(n)
    rhs = np.empty(n)
    tmp_m = np.empty(n)
    tmp_c = np.empty(n)
    du = np.empty(n)
    unit = np.empty(n)
    worst = 0
    for i in range(1, x_contact.size):
        b[1] = -1.0
        for h in range(n_modes):
            b[2 + h] = scale * math.sin((h + 1) * math.pi * x_contact[i] / length)
        for r in range(n):
            tmp_m[r] = a2 * v[r] + a3 * acc[r]
            tmp_c[r] = a4 * v[r] + a5 * acc[r]
        for r in range(n):
            s = gravity[r]
            for q in range(n):
                s += -k[r, q] * u[q] + m[r, q] * tmp_m[q] + c[r, q] * tmp_c[q]
            rhs[r] = s
        for j in range(void_rows.size):  # explicit unilateral support at the predictor
            r = void_rows[j]
            u_pred = u[r] + dt * v[r] + pred_u * acc[r]
            closing = u_pred - void_gap[j]
            if closing > 0.0:
                rhs[r] -= max(void_k[j] * closing + void_c[j] * (v[r] + pred_v * acc[r]), 0.0)
        comp = 0.0
        compliance = residual
        for r in range(n):
            s1 = 0.0
            s2 = 0.0
            for q in range(n):
                s1 += k_eff_inv[r, q] * rhs[q]
                s2 += k_eff_inv[r, q] * b[q]
            du[r] = s1
            unit[r] = s2
            comp -= b[r] * (u[r] + s1)
            compliance += b[r] * s2
        f, iters = solve_contact(comp - irregularity[i], compliance, g)
        if iters < 0:
            worst = -1
        elif worst >= 0 and iters > worst:
            worst = iters
        for r in range(n):
            d = du[r] + unit[r] * f
            acc_new = a0 * d - a2 * v[r] - a3 * acc[r]
            v[r] += dt * ((1.0 - gamma) * acc[r] + gamma * acc_new)
            u[r] += d
            acc[r] = acc_new
        force[i] = f
        z_v[i] = u[0]
        z_w[i] = u[1]
        zr = residual * f
        for h in range(n_modes):
            zr += b[2 + h] * u[2 + h]
        z_r[i] = zr
        for j in range(sleepers.size):
            out_disp[i, j] = u[sleepers[j]]
            out_vel[i, j] = v[sleepers[j]]
            s = 0.0
            for h in range(n_modes):
                s += rail_rows[j, h] * u[2 + h]
            out_rail[i, j] = s
        spot = ldv_sleeper[i]
        ldv_vel[i] = v[2 + n_modes + spot] if spot >= 0 else np.nan
    return worst


def integrate_numba_baseline_pass(setup: Any) -> Integration:
    """Integrate a :class:`~railldv.dynamics.simulate.PassSetup` with the dense numba loop."""
    sim = setup.config.simulation
    dt, gamma, beta = sim.time_step_s, sim.newmark_gamma, sim.newmark_beta
    track, vehicle = setup.track, setup.vehicle
    nm = track.n_modes
    n = 2 + track.n_dof
    m, c, k = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    m[:2, :2], c[:2, :2], k[:2, :2] = vehicle.mass, vehicle.damping, vehicle.stiffness
    m[2:, 2:], c[2:, 2:], k[2:, 2:] = track.mass, track.damping, track.stiffness
    gravity = np.zeros(n)
    gravity[:2] = vehicle.gravity_force
    a0, a1 = 1.0 / (beta * dt * dt), gamma / (beta * dt)
    coef = np.array([dt, gamma, a0, 1.0 / (beta * dt), 1.0 / (2.0 * beta) - 1.0,
                     gamma / beta - 1.0, dt / 2.0 * (gamma / beta - 2.0),
                     dt * dt * (0.5 - beta), dt * (1.0 - gamma)])
    k_eff_inv = np.linalg.inv(k + a0 * m + a1 * c)
    x, rec = setup.x_contact, setup.recorded
    out = empty_integration(x.size, rec.size)
    record_initial(out, track, setup.static, float(x[0]), rec, int(setup.ldv_sleeper[0]))
    u = np.concatenate([setup.static.vehicle_displacement, setup.static.track_displacement])
    b0 = np.zeros(n)
    b0[1] = -1.0
    b0[2 : 2 + nm] = track.shapes(x[:1])[0]
    uni = np.flatnonzero(track.supports.unilateral)
    void_rows = (2 + nm + uni).astype(np.int64)
    void_k = track.supports.sleeper_pad_stiffness_n_per_m[uni].astype(float)
    void_c = track.supports.sleeper_pad_damping_n_s_per_m[uni].astype(float)
    void_gap = (np.zeros(0) if uni.size == 0 else track.supports.support_gap_m[uni]).astype(float)
    force0 = gravity + b0 * setup.static.contact_force_n - k @ u
    force0[void_rows] -= np.maximum(void_k * (u[void_rows] - void_gap), 0.0)  # closed voids
    acc = np.linalg.solve(m, force0)
    worst = _dense_newmark(
        k_eff_inv, m, c, k, gravity, coef, x, setup.irregularity, nm, track.length_m,
        track.mode_scale, vehicle.hertz_coefficient, track.contact_residual_m_per_n, u,
        np.zeros(n), acc, (2 + nm + rec).astype(np.int64),
        np.ascontiguousarray(track.sleeper_shapes[rec]), setup.ldv_sleeper,
        out.contact_force, out.vehicle_displacement, out.wheel_displacement,
        out.rail_displacement_contact, out.sleeper_displacement, out.sleeper_velocity,
        out.rail_displacement, out.ldv_velocity, void_rows, void_k, void_c, void_gap)
    out.max_contact_iterations = worst
    return out
