"""Numba kernels: mode shapes, the implicit Hertz contact solve, the Newmark step loops.

:func:`newmark_pass` is the production loop (the structured Newmark of
:mod:`railldv.dynamics.solver`): it runs :func:`newmark_block` over the blocks of a
pass with each block's contact shapes (:mod:`railldv.dynamics.taylor`) in the same
compiled call, so no Python runs between blocks. :func:`mode_shape_rows`,
:func:`solve_contact` and :func:`vehicle_predict` are shared with the modal kernel of
:mod:`railldv.dynamics.modal`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from railldv.dynamics.taylor import block_end, block_shapes

# Reassociation/contraction only: NaN and inf keep their IEEE meaning.
_FAST = {"nsz", "arcp", "contract", "reassoc"}

#: Newton iterations allowed for one contact solve (it converges in a few).
MAX_CONTACT_ITERATIONS = 60


#: mode_shape_rows recomputes the base angle exactly every this many rows.
RESYNC_ROWS = 32


@njit(cache=True)
def mode_shape_rows(x, n_modes, length, scale, out):
    """out[k, h] = scale sin((h+1) pi x[k] / length) for uniformly spaced x.

    Exact rows (every ``RESYNC_ROWS`` rows and the last) take the base angle
    pi x_k / l from sin/cos and the harmonics h by complex rotation within the row;
    the rows in between rotate each harmonic by its own step (h+1) pi dx / l, all
    harmonics at once (independent, so the loop vectorises). The round-off stays
    within ~(32 + n_m) eps while no sin/cos is evaluated for most rows.
    """
    n = x.shape[0]
    span = n - 2 if n > 2 else 1
    d = math.pi * (x[span] - x[0]) / (span * length) if n > 1 else 0.0
    cos_h = np.empty(n_modes)
    sin_h = np.empty(n_modes)
    step_c = np.empty(n_modes)
    step_s = np.empty(n_modes)
    for h in range(n_modes):
        step_c[h] = math.cos((h + 1) * d)
        step_s[h] = math.sin((h + 1) * d)
    for k in range(n):
        if k % RESYNC_ROWS == 0 or k == n - 1:
            theta = math.pi * x[k] / length
            c1 = math.cos(theta)
            s1 = math.sin(theta)
            c = c1
            s = s1
            for h in range(n_modes):
                cos_h[h] = c
                sin_h[h] = s
                c, s = c * c1 - s * s1, s * c1 + c * s1
        else:
            for h in range(n_modes):
                c = cos_h[h]
                s = sin_h[h]
                cos_h[h] = c * step_c[h] - s * step_s[h]
                sin_h[h] = s * step_c[h] + c * step_s[h]
        for h in range(n_modes):
            out[k, h] = scale * sin_h[h]


@njit(cache=True)
def sleeper_under_spot(x_contact, offset, spacing, width, n_sleepers, out):
    """out[k] = the sleeper i with |x_k + offset - x_si| < width / 2, else -1 (one pass).

    The nearest sleeper centre x_si = (i + 1/2) spacing is rint(spot / spacing - 1/2),
    as the NumPy expression it replaces (measured 6.5 ms of a ``ballasted`` pass).
    """
    for k in range(x_contact.shape[0]):
        spot = x_contact[k] + offset
        nearest = int(np.rint(spot / spacing - 0.5))
        inside = 0 <= nearest < n_sleepers
        centre = (min(max(nearest, 0), n_sleepers - 1) + 0.5) * spacing
        out[k] = nearest if inside and abs(spot - centre) < width / 2 else -1


@njit(cache=True)
def solve_contact(compression_free, compliance, g):
    """Hertz contact force F with F = ((d - s F)/G)^(3/2) for d - s F > 0, else F = 0.

    ``compression_free`` is d, the compression if F were zero; ``compliance`` s > 0
    is how much F reduces it. With delta = d - s F the equation is
    phi(delta) = delta + c delta^(3/2) - d = 0 (c = s / G^(3/2)): phi is increasing and
    convex, so Newton from delta = d (where phi >= 0) decreases monotonically to the
    unique root delta*, never leaving (0, d]. With a = sqrt(delta_k), b = sqrt(delta*)
    the error after a step is exactly e_{k+1} = c (a - b)^2 (a + 2 b) / (2 phi'(delta_k)),
    so e_{k+1} <= K e_k^2 with K = c / (2 a phi'(delta_k)); as e_k < a^2, K e_k < 1/3,
    hence e_k < 1.5 |step| and e_{k+1} < 2.25 K step^2. The solve stops once that bound
    is below 1e-15 d (the former test waited for the next step to fall below it, one
    more iteration). Returns (F, iterations); iterations < 0 if it did not converge.
    """
    if not compression_free > 0.0:
        return 0.0, 0
    inv_g15 = 1.0 / (g * math.sqrt(g))
    c = compliance * inv_g15
    delta = compression_free
    for it in range(1, MAX_CONTACT_ITERATIONS + 1):
        root = math.sqrt(delta)
        phi = delta + c * delta * root - compression_free
        dphi = 1.0 + 1.5 * c * root
        step = phi / dphi
        delta -= step
        if delta <= 0.0:  # cannot happen in exact arithmetic; guard round-off
            delta = 0.5 * (delta + step)
        # 2.25 K step^2 <= 1e-15 d, multiplied through by 2 a phi' > 0
        if 2.25 * c * step * step <= 2e-15 * compression_free * root * dphi:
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


@njit(cache=True, fastmath=_FAST, inline="always")
def add_matvec_rows4(m, x, y):
    """y += m @ x, four rows at a time (rows a multiple of 4): four independent sums.

    Measured faster here than the column (axpy) order, whose every update of y waits
    for the previous store.
    """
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
        y[i] += a0
        y[i + 1] += a1
        y[i + 2] += a2
        y[i + 3] += a3


@njit(cache=True, fastmath=_FAST, inline="always")
def add_matvec_t_rows4(m, x, y):
    """y += m.T @ x, four rows of m per pass over y (rows a multiple of 4).

    Reads the same row-major m as :func:`add_matvec_rows4`, so the two products of a
    step share one matrix in L1 (measured 10-15 % faster per step than a second,
    transposed copy); four rows per pass make one store of y per four products.
    """
    n_row, n_col = m.shape
    for i in range(0, n_row, 4):
        x0 = x[i]
        x1 = x[i + 1]
        x2 = x[i + 2]
        x3 = x[i + 3]
        for j in range(n_col):
            y[j] += (m[i, j] * x0 + m[i + 1, j] * x1) + (m[i + 2, j] * x2 + m[i + 3, j] * x3)


@njit(cache=True, fastmath=_FAST)
def newmark_block(
    lam, g, supports, coef, state, proj, r, w, r_z, pa,
    zeta, z_e, ldv_idx,
    veh_a, veh_b0, veh_b1, veh_grav, veh_y, force_prev, hertz,
    force, z_w, z_v, z_r, rec, out_disp, out_vel, out_rail, ldv_vel,
):
    """Advance ``force.shape[0]`` Newmark steps of track + vehicle with implicit contact.

    The rail is in the coordinates eta of :mod:`railldv.dynamics.solver` (q = V eta,
    V^T T V = I, V^T Omega V = diag(lam)), so that the free acceleration of each rail
    coordinate is -lam_j eta~_j plus the pads' pull G^T w (G = Zs V): the coordinates
    update independently and the only products are G^T w and G a_eta, n_s x n_m each.
    Track arrays are zero-padded (rail coordinates to ``mp``, sleepers to ``sp``
    entries, multiples of 8 and 4); padded entries have zero coefficients and stay exactly
    zero. Track state (in place): ``state`` rows u, v, a over (eta, sleepers); ``proj`` rows
    G u, G v, G a (the rail at the sleepers, carried by the same linear updates).
    ``supports`` rows k_r, c_r, k_s, c_s, sigma, 1/D and, of unilateral supports
    (zero elsewhere), k_s, c_s, gap; ``coef`` = (dt, dt^2 (1/2 - beta), dt (1 - gamma),
    beta dt^2, gamma dt, s_res), s_res the rail's residual flexibility under the wheel.
    ``r``, ``w``, ``r_z``, ``pa`` are scratch. Per local step k (n -> n+1):
    zeta[k, :mp] = V^T Z(x_{n+1}) (the contact point in eta: load and displacement);
    z_e[k] the irregularity at x_{n+1}; ldv_idx[k] the sleeper under the LDV spot (-1:
    none). Returns (last force, worst contact iterations, or -1 if a solve failed).
    """
    sp = supports.shape[1]
    mp = lam.shape[0]
    dt, c1, c2, cb, cg, s_res = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5]
    u_q, v_q, a_q = state[0, :mp], state[1, :mp], state[2, :mp]
    u_z, v_z, a_z = state[0, mp:], state[1, mp:], state[2, mp:]
    p_u, p_v, p_a = proj[0], proj[1], proj[2]
    k_r, c_r, k_s, c_s = supports[0], supports[1], supports[2], supports[3]
    sigma, d_inv = supports[4], supports[5]
    k_u, c_u, gap = supports[6], supports[7], supports[8]
    pred = np.empty(4)
    s_wheel = veh_b1[1, 1]
    f_prev = force_prev
    worst = 0
    n_rec = rec.shape[0]
    all_recorded = True
    for c in range(n_rec):
        all_recorded = all_recorded and rec[c] == c
    for k in range(force.shape[0]):
        # Newmark predictors u~, v~ in place (the corrections follow below)
        for j in range(mp):
            u_q[j] += dt * v_q[j] + c1 * a_q[j]
            v_q[j] += c2 * a_q[j]
            r[j] = -lam[j] * u_q[j]
        for i in range(sp):
            u_z[i] += dt * v_z[i] + c1 * a_z[i]
            v_z[i] += c2 * a_z[i]
            p_u[i] += dt * p_v[i] + c1 * p_a[i]
            p_v[i] += c2 * p_a[i]
            pad = k_r[i] * (p_u[i] - u_z[i]) + c_r[i] * (p_v[i] - v_z[i])
            # unilateral (voided) support, explicit at the predictor: pushes only once
            # the sleeper has closed its gap, never pulls (zero rows elsewhere)
            closing = u_z[i] - gap[i]
            push = max(k_u[i] * closing + c_u[i] * v_z[i], 0.0) if closing > 0.0 else 0.0
            rz = pad - k_s[i] * u_z[i] - c_s[i] * v_z[i] - push
            r_z[i] = rz
            w[i] = sigma[i] * rz * d_inv[i] - pad
        add_matvec_t_rows4(g, w, r)  # r += G^T w
        zr_free = 0.0
        s_track = 0.0
        for j in range(mp):
            zj = zeta[k, j]
            zr_free += zj * (u_q[j] + cb * r[j])
            s_track += zj * zj
        s_track = cb * s_track + s_res
        vehicle_predict(veh_a, veh_b0, veh_b1, veh_grav, veh_y, f_prev, pred)
        f_new, iters = solve_contact(pred[1] - zr_free - z_e[k], s_wheel + s_track, hertz)
        if iters < 0:
            worst = -1
        elif worst >= 0 and iters > worst:
            worst = iters
        for c in range(4):
            veh_y[c] = pred[c] - veh_b1[c, 1] * f_new
        # corrections with the contact force
        for j in range(mp):
            aj = r[j] + f_new * zeta[k, j]
            a_q[j] = aj
            u_q[j] += cb * aj
            v_q[j] += cg * aj
        for i in range(sp):
            pa[i] = 0.0
        add_matvec_rows4(g, a_q, pa)  # pa = G a_eta
        for i in range(sp):
            az = (r_z[i] + sigma[i] * pa[i]) * d_inv[i]
            p_a[i] = pa[i]
            p_u[i] += cb * pa[i]
            p_v[i] += cg * pa[i]
            a_z[i] = az
            u_z[i] += cb * az
            v_z[i] += cg * az
        if all_recorded:  # the default: plain row copies, which vectorise
            for i in range(n_rec):
                out_disp[k, i] = u_z[i]
                out_vel[k, i] = v_z[i]
                out_rail[k, i] = p_u[i]
        else:
            for c in range(n_rec):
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



#: newmark_pass failure codes (0: none)
CONTACT_FAILED = 1
NON_FINITE = 2


@njit(cache=True)
def _all_finite(state):
    for r in range(state.shape[0]):
        for j in range(state.shape[1]):
            if not math.isfinite(state[r, j]):
                return False
    return True


@njit(cache=True)
def _project(g, state, proj):
    """proj[r] = G state[r, :mp] for the rows u, v, a (the rail at the sleepers)."""
    sp, mp = g.shape
    for r in range(3):
        for i in range(sp):
            acc = 0.0
            for j in range(mp):
                acc += g[i, j] * state[r, j]
            proj[r, i] = acc


@njit(cache=True)
def newmark_pass(
    x_contact, first, last, block_steps, n_modes, length, scale, basis, coeff, powers,
    zeta, lam, g, supports, coef, state, proj, r, w, r_z, pa, z_e, ldv_idx,
    veh_a, veh_b0, veh_b1, veh_grav, veh_y, force_prev, hertz,
    force, z_w, z_v, z_r, rec, out_disp, out_vel, out_rail, ldv_vel,
):
    """Steps ``first`` -> ``last`` of a pass, in blocks of ``block_steps`` (outputs: rows n).

    Per block: zeta = V^T Z(x_{n+1}) at its contact positions (``basis`` is V with zero
    columns up to mp; :func:`railldv.dynamics.taylor.block_shapes`, which needs a block
    short enough in radians of the top mode, so fast passes take shorter blocks), the
    rail re-projected onto the sleepers exactly (no drift of the carried G u, G v, G a),
    then :func:`newmark_block`. The per-step arrays (``z_e``, ``ldv_idx`` and the outputs)
    are indexed by step n over the whole pass. Stops after the first block whose contact
    solve failed or whose state is not finite. Returns (last force, worst contact
    iterations, the step reached, failure code: 0, CONTACT_FAILED or NON_FINITE).
    """
    f_prev = force_prev
    worst = 0
    start = first
    while start < last:
        stop = block_end(x_contact, start, min(start + block_steps, last), n_modes, length)
        nb = stop - start
        block_shapes(x_contact[start + 1 : stop + 1], n_modes, length, scale, basis, coeff,
                     powers, zeta[:nb])
        _project(g, state, proj)
        lo, hi = start + 1, stop + 1
        f_prev, iters = newmark_block(
            lam, g, supports, coef, state, proj, r, w, r_z, pa,
            zeta[:nb], z_e[lo:hi], ldv_idx[lo:hi],
            veh_a, veh_b0, veh_b1, veh_grav, veh_y, f_prev, hertz,
            force[lo:hi], z_w[lo:hi], z_v[lo:hi], z_r[lo:hi], rec, out_disp[lo:hi],
            out_vel[lo:hi], out_rail[lo:hi], ldv_vel[lo:hi],
        )
        if iters < 0:
            return f_prev, worst, stop, CONTACT_FAILED
        worst = max(worst, iters)
        if not (math.isfinite(f_prev) and _all_finite(state)):
            return f_prev, worst, stop, NON_FINITE
        start = stop
    return f_prev, worst, last, 0
