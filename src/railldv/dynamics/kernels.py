"""Numba kernels: mode shapes, the implicit Hertz contact solve, the Newmark step loops.

:func:`newmark_block` is the production loop (the structured physical-coordinate
Newmark of :mod:`railldv.dynamics.solver`); :func:`vehicle_predict` is shared
with the modal kernel of :mod:`railldv.dynamics.modal`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Reassociation/contraction only: NaN and inf keep their IEEE meaning.
_FAST = {"nsz", "arcp", "contract", "reassoc"}

#: Newton iterations allowed for one contact solve (it converges in a few).
MAX_CONTACT_ITERATIONS = 60


#: mode_shape_rows recomputes the base angle exactly every this many rows.
RESYNC_ROWS = 32


@njit(cache=True)
def mode_shape_rows(x, n_modes, length, scale, out):
    """out[k, h] = scale sin((h+1) pi x[k] / length) for uniformly spaced x.

    Both the base angle pi x_k / l (from row to row, recomputed exactly every
    ``RESYNC_ROWS`` rows and at the last row) and the harmonics h (within a row)
    advance by complex rotation, so the round-off stays within ~(32 + n_m) eps
    while no sin/cos is evaluated for most rows.
    """
    n = x.shape[0]
    span = n - 2 if n > 2 else 1
    d = math.pi * (x[span] - x[0]) / (span * length) if n > 1 else 0.0
    cd = math.cos(d)
    sd = math.sin(d)
    c1 = 1.0
    s1 = 0.0
    for k in range(n):
        if k % RESYNC_ROWS == 0 or k == n - 1:
            theta = math.pi * x[k] / length
            c1 = math.cos(theta)
            s1 = math.sin(theta)
        else:
            c1, s1 = c1 * cd - s1 * sd, s1 * cd + c1 * sd
        c = c1
        s = s1
        for h in range(n_modes):
            out[k, h] = scale * s
            c, s = c * c1 - s * s1, s * c1 + c * s1


@njit(cache=True)
def solve_contact(compression_free, compliance, g):
    """Hertz contact force F with F = ((d - s F)/G)^(3/2) for d - s F > 0, else F = 0.

    ``compression_free`` is d, the compression if F were zero; ``compliance`` s > 0
    is how much F reduces it. With delta = d - s F the equation is
    phi(delta) = delta + s (delta/G)^(3/2) - d = 0: phi is increasing and convex,
    so Newton from delta = d (where phi >= 0) decreases monotonically to the
    unique root, never leaving (0, d]. Returns (F, iterations); iterations < 0
    if it did not converge.
    """
    if not compression_free > 0.0:
        return 0.0, 0
    inv_g15 = 1.0 / (g * math.sqrt(g))
    delta = compression_free
    for it in range(1, MAX_CONTACT_ITERATIONS + 1):
        root = math.sqrt(delta)
        force = delta * root * inv_g15
        phi = delta + compliance * force - compression_free
        dphi = 1.0 + 1.5 * compliance * root * inv_g15
        step = phi / dphi
        delta -= step
        if delta <= 0.0:  # cannot happen in exact arithmetic; guard round-off
            delta = 0.5 * (delta + step)
        if abs(step) <= 1e-15 * compression_free:
            root = math.sqrt(delta)
            return delta * root * inv_g15, it
    root = math.sqrt(delta)
    return delta * root * inv_g15, -1




@njit(cache=True, inline="always")
def vehicle_predict(veh_a, veh_b0, veh_b1, veh_grav, veh_y, force_prev, pred):
    """Vehicle state at n+1 without the contact force of n+1 (that enters as -b1[:, 1] F)."""
    fw0 = veh_grav[1] - force_prev
    for r in range(4):
        acc = veh_b0[r, 0] * veh_grav[0] + veh_b0[r, 1] * fw0
        acc += veh_b1[r, 0] * veh_grav[0] + veh_b1[r, 1] * veh_grav[1]
        for c in range(4):
            acc += veh_a[r, c] * veh_y[c]
        pred[r] = acc


@njit(cache=True, fastmath=_FAST)
def newmark_block(
    top, zs, supports, coef, state, proj, xbuf, aq_free, pa_free,
    z_next, gz, z_e, ldv_idx,
    veh_a, veh_b0, veh_b1, veh_grav, veh_y, force_prev, g,
    force, z_w, z_v, z_r, rec, out_disp, out_vel, out_rail, ldv_vel,
):
    """Advance ``force.shape[0]`` Newmark steps of track + vehicle with implicit contact.

    Every track array is zero-padded (rail modes to ``mp``, sleepers to ``sp``
    entries, both multiples of 32) so that all loops vectorise; padded entries
    have zero coefficients and stay exactly zero. Track state (in place):
    ``state`` rows u, v, a over (modes, sleepers); ``proj`` rows Zs u_q, Zs v_q,
    Zs a_q (the rail at the sleepers, carried by the same linear updates).
    ``top`` maps (u~_q, w) to a_q at zero contact force and ``zs`` is Zs (both with
    rows only up to a multiple of 4; the remaining entries of ``aq_free`` and
    ``pa_free`` stay zero); ``supports`` rows k_r, c_r, k_s, c_s, sigma, 1/D and, of
    unilateral supports (zero elsewhere), k_s, c_s, gap;
    ``coef`` = (dt, dt^2 (1/2 - beta), dt (1 - gamma), beta dt^2, gamma dt, s_res), s_res
    the rail's residual flexibility under the wheel (in series with the contact).
    Per local step k (n -> n+1): z_next[k] = Z(x_{n+1}); gz[k] = (T^-1 Z(x_{n+1}),
    Zs T^-1 Z(x_{n+1})), the track's response to a unit contact force; z_e[k] the
    irregularity at x_{n+1}; ldv_idx[k] the sleeper under the LDV spot (-1: none).
    Returns (last force, worst contact iterations, or -1 if a contact solve failed).
    """
    sp = supports.shape[1]
    mp = state.shape[1] - sp
    dt, c1, c2, cb, cg, s_res = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5]
    u_q, v_q, a_q = state[0, :mp], state[1, :mp], state[2, :mp]
    u_z, v_z, a_z = state[0, mp:], state[1, mp:], state[2, mp:]
    p_u, p_v, p_a = proj[0], proj[1], proj[2]
    k_r, c_r, k_s, c_s = supports[0], supports[1], supports[2], supports[3]
    sigma, d_inv = supports[4], supports[5]
    k_u, c_u, gap = supports[6], supports[7], supports[8]
    r_z = np.empty(sp)
    pred = np.empty(4)
    s_wheel = veh_b1[1, 1]
    f_prev = force_prev
    worst = 0
    for k in range(force.shape[0]):
        # Newmark predictors u~, v~ in place (the corrections follow below)
        for h in range(mp):
            u_q[h] += dt * v_q[h] + c1 * a_q[h]
            v_q[h] += c2 * a_q[h]
            xbuf[h] = u_q[h]
        for i in range(sp):
            u_z[i] += dt * v_z[i] + c1 * a_z[i]
            v_z[i] += c2 * a_z[i]
            p_u[i] += dt * p_v[i] + c1 * p_a[i]
            p_v[i] += c2 * p_a[i]
            pad = k_r[i] * (p_u[i] - u_z[i]) + c_r[i] * (p_v[i] - v_z[i])
            rz = pad - k_s[i] * u_z[i] - c_s[i] * v_z[i]
            # unilateral (voided) support, explicit at the predictor: pushes only once
            # the sleeper has closed its gap, never pulls (zero rows elsewhere)
            closing = u_z[i] - gap[i]
            if closing > 0.0:
                rz -= max(k_u[i] * closing + c_u[i] * v_z[i], 0.0)
            r_z[i] = rz
            xbuf[mp + i] = sigma[i] * rz * d_inv[i] - pad
        matvec_rows4(top, xbuf, aq_free)
        matvec_rows4(zs, aq_free, pa_free)
        zr_free = 0.0
        s_track = 0.0
        for h in range(mp):
            zr_free += z_next[k, h] * (u_q[h] + cb * aq_free[h])
            s_track += z_next[k, h] * gz[k, h]
        s_track = cb * s_track + s_res
        vehicle_predict(veh_a, veh_b0, veh_b1, veh_grav, veh_y, f_prev, pred)
        f_new, iters = solve_contact(pred[1] - zr_free - z_e[k], s_wheel + s_track, g)
        if iters < 0:
            worst = -1
        elif worst >= 0 and iters > worst:
            worst = iters
        for r in range(4):
            veh_y[r] = pred[r] - veh_b1[r, 1] * f_new
        # corrections with the contact force
        for h in range(mp):
            ah = aq_free[h] + f_new * gz[k, h]
            a_q[h] = ah
            u_q[h] += cb * ah
            v_q[h] += cg * ah
        for i in range(sp):
            pa = pa_free[i] + f_new * gz[k, mp + i]
            az = (r_z[i] + sigma[i] * pa) * d_inv[i]
            p_a[i] = pa
            p_u[i] += cb * pa
            p_v[i] += cg * pa
            a_z[i] = az
            u_z[i] += cb * az
            v_z[i] += cg * az
        for c in range(rec.shape[0]):
            i = rec[c]
            out_disp[k, c] = u_z[i]
            out_vel[k, c] = v_z[i]
            out_rail[k, c] = p_u[i]
        spot = ldv_idx[k]
        ldv_vel[k] = v_z[spot] if spot >= 0 else np.nan
        force[k] = f_new
        z_w[k] = veh_y[1]
        z_v[k] = veh_y[0]
        z_r[k] = zr_free + s_track * f_new
        f_prev = f_new
    return f_prev, worst


@njit(cache=True, fastmath=_FAST, inline="always")
def matvec_rows4(m, x, y):
    """y = m @ x, four rows at a time (rows a multiple of 4): four independent sums."""
    n_row, n_col = m.shape
    for i in range(0, n_row, 4):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        a3 = 0.0
        for j in range(n_col):
            xj = x[j]
            a0 += m[i, j] * xj
            a1 += m[i + 1, j] * xj
            a2 += m[i + 2, j] * xj
            a3 += m[i + 3, j] * xj
        y[i] = a0
        y[i + 1] = a1
        y[i + 2] = a2
        y[i + 3] = a3
