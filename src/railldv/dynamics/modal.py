"""Alternative exact integrator: the track's Newmark step diagonalised (kept for cross-checks).

The track is linear and its only input is the contact force F_n acting through
the mode shapes Z(x_n). One Newmark step is the affine map
y_{n+1} = A y_n + B0 f_n + B1 f_{n+1} with f_n = [Z(x_n); 0] F_n
(:func:`railldv.dynamics.newmark.newmark_affine`). With A = W Lambda W^-1 and
xi = W^-1 y, the shifted modal state eta_n = xi_n - P1 Z_n F_n (P1 = W^-1 B1)
obeys

    eta_{n+1} = Lambda eta_n + Q Z_n F_n,   Q = Lambda P1 + P0,

and the rail under the wheel is z_r(x_{n+1}) = Re(R_{n+1} . eta_{n+1}) + s_{n+1} F_{n+1}
with R_n = Z_n^T W_q (weighted) and s_n = Z_n^T B1_qq Z_n > 0. Q Z_n, R_n and s_n
are computed per block of steps by matrix products; the sequential loop
(:func:`modal_block`) does the diagonal update, one dot product, the vehicle
step and the contact solve; the physical outputs are recovered per block by one
more product. It is Newmark exactly up to round-off, but its per-step
projections in and out of modal space cost more than the structured product of
:mod:`railldv.dynamics.solver` (measured by ``railldv bench dynamics``), so it
serves as an independent check of that integrator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from railldv.dynamics.kernels import _FAST, mode_shape_rows, solve_contact, vehicle_predict
from railldv.dynamics.model import StaticState, TrackModel
from railldv.dynamics.newmark import diagonalise, newmark_affine, state_scale
from railldv.dynamics.solver import (
    BLOCK_STEPS,
    Integration,
    ProgressCallback,
    VehicleOperator,
    check_block,
    empty_integration,
    record_initial,
)


@dataclass(frozen=True)
class ModalOperator:
    """Precomputed matrices of the diagonal track recurrence for one track and dt."""

    eigenvalues: np.ndarray  # (J,) complex
    q_matrix: np.ndarray  # (n_m, 2J): Z_n @ q_matrix = (Re, Im) of Q Z_n
    r_matrix: np.ndarray  # (n_m, 2J): Z_n @ r_matrix = (Re, Im) of R_n
    b1_qq: np.ndarray  # (n_m, n_m)
    inverse_rows: np.ndarray  # (J, 2n) complex, kept rows of W^-1
    p1: np.ndarray  # (J, n_m) complex
    vectors: np.ndarray  # (2n, J) complex, weighted kept columns of W
    b1_q: np.ndarray  # (2n, n_m)
    condition: float

    def output_matrix(self, functionals: np.ndarray) -> np.ndarray:
        """M_out with rows @ M_out = functionals @ y, rows = (Re eta, Im eta, Z F)."""
        ow = functionals @ self.vectors
        return np.ascontiguousarray(np.vstack([ow.real.T, -ow.imag.T, (functionals @ self.b1_q).T]))


def build_modal_operator(track: TrackModel, dt: float, gamma: float, beta: float):
    """Diagonalise the track's Newmark step and form Q, R and B1_qq."""
    nm = track.n_modes
    a, b0, b1 = newmark_affine(track.mass, track.damping, track.stiffness, dt, gamma, beta)
    dg = diagonalise(a, state_scale(track.mass, track.stiffness, dt))
    p0 = dg.inverse_rows @ b0[:, :nm]
    p1 = dg.inverse_rows @ b1[:, :nm]
    q = dg.eigenvalues[:, None] * p1 + p0
    weighted = dg.vectors * dg.weights[None, :]
    rw = weighted[:nm, :]
    return ModalOperator(
        eigenvalues=dg.eigenvalues,
        q_matrix=np.ascontiguousarray(np.hstack([q.real.T, q.imag.T])),
        r_matrix=np.ascontiguousarray(np.hstack([rw.real, rw.imag])),
        b1_qq=np.ascontiguousarray(b1[:nm, :nm]),
        inverse_rows=dg.inverse_rows,
        p1=p1,
        vectors=weighted,
        b1_q=b1[:, :nm],
        condition=dg.condition,
    )


def output_functionals(track: TrackModel, recorded: np.ndarray) -> np.ndarray:
    """Rows over y = (u, v): velocity of every sleeper, then displacement and rail of recorded."""
    nm, n = track.n_modes, track.n_dof
    ns = track.sleeper_positions_m.size
    vel = np.zeros((ns, 2 * n))
    vel[np.arange(ns), n + nm + np.arange(ns)] = 1.0
    disp = np.zeros((recorded.size, 2 * n))
    disp[np.arange(recorded.size), nm + recorded] = 1.0
    rail = np.zeros((recorded.size, 2 * n))
    rail[:, :nm] = track.shapes(track.sleeper_positions_m[recorded])
    return np.vstack([vel, disp, rail])


def split_outputs(out: Integration, rows: slice, values: np.ndarray, n_s: int,
                  recorded: np.ndarray, ldv_sleeper: np.ndarray) -> None:
    """Distribute (velocity of all sleepers, displacement, rail) rows into ``out``."""
    nr = recorded.size
    out.sleeper_velocity[rows] = values[:, recorded]
    out.sleeper_displacement[rows] = values[:, n_s : n_s + nr]
    out.rail_displacement[rows] = values[:, n_s + nr :]
    spot = ldv_sleeper[rows]
    on = spot >= 0
    ldv = np.full(spot.size, np.nan)
    ldv[on] = values[np.flatnonzero(on), spot[on]]
    out.ldv_velocity[rows] = ldv


def integrate_modal(
    track: TrackModel,
    op: ModalOperator,
    vehicle_op: VehicleOperator,
    static: StaticState,
    x_contact: np.ndarray,
    irregularity: np.ndarray,
    recorded: np.ndarray,
    ldv_sleeper: np.ndarray,
    *,
    progress: ProgressCallback | None = None,
    block_steps: int = BLOCK_STEPS,
) -> Integration:
    """Same contract as :func:`railldv.dynamics.solver.integrate`."""
    nm, ns = track.n_modes, track.sleeper_positions_m.size
    n_t, n_steps = x_contact.size, x_contact.size - 1
    out = empty_integration(n_t, recorded.size)
    record_initial(out, track, static, float(x_contact[0]), recorded, int(ldv_sleeper[0]))
    out_matrix = op.output_matrix(output_functionals(track, recorded))
    n_j = op.eigenvalues.size

    y0 = np.concatenate([static.track_displacement, np.zeros(track.n_dof)])
    z0 = track.shapes(x_contact[:1])[0]
    eta = op.inverse_rows @ y0 - op.p1 @ z0 * static.contact_force_n
    eta_re, eta_im = np.ascontiguousarray(eta.real), np.ascontiguousarray(eta.imag)
    lam_re = np.ascontiguousarray(op.eigenvalues.real)
    lam_im = np.ascontiguousarray(op.eigenvalues.imag)
    veh_y = np.array([*static.vehicle_displacement, 0.0, 0.0])

    nb_max = min(block_steps, max(n_steps, 1))
    z_block = np.empty((nb_max + 1, nm))
    qz, rz = np.empty((nb_max, 2 * n_j)), np.empty((nb_max, 2 * n_j))
    tmp = np.empty((nb_max, nm))
    rows = np.empty((nb_max, 2 * n_j + nm))
    values = np.empty((nb_max, out_matrix.shape[1]))
    f_prev, worst = float(static.contact_force_n), 0
    for start in range(0, n_steps, block_steps):
        stop = min(start + block_steps, n_steps)
        nb = stop - start
        zb = z_block[: nb + 1]
        mode_shape_rows(x_contact[start : stop + 1], nm, track.length_m, track.mode_scale, zb)
        np.dot(zb[:nb], op.q_matrix, out=qz[:nb])
        np.dot(zb[1:], op.r_matrix, out=rz[:nb])
        np.dot(zb[1:], op.b1_qq, out=tmp[:nb])
        s_track = np.einsum("ij,ij->i", tmp[:nb], zb[1:]) + track.contact_residual_m_per_n
        sl = slice(start + 1, stop + 1)
        f_prev, w = modal_block(
            lam_re, lam_im, eta_re, eta_im, qz[:nb], rz[:nb], s_track, irregularity[sl], zb[1:],
            vehicle_op.a, vehicle_op.b0, vehicle_op.b1, vehicle_op.gravity, veh_y, f_prev,
            vehicle_op.hertz_coefficient,
            out.contact_force[sl], out.wheel_displacement[sl], out.vehicle_displacement[sl],
            out.rail_displacement_contact[sl], rows[:nb],
        )
        check_block(w, f_prev, eta_re, x_contact[stop])
        worst = max(worst, w)
        np.dot(rows[:nb], out_matrix, out=values[:nb])
        split_outputs(out, sl, values[:nb], ns, recorded, ldv_sleeper)
        if progress is not None:
            progress(stop, n_steps)
    out.max_contact_iterations = worst
    return out


@njit(cache=True, fastmath=_FAST)
def modal_block(
    lam_re, lam_im, eta_re, eta_im, qz, rz, s_track, z_e, z_next,
    veh_a, veh_b0, veh_b1, veh_grav, veh_y, force_prev, g,
    force, z_w, z_v, z_r, rows,
):
    """Advance ``force.shape[0]`` steps of the diagonal recurrence in place.

    Per local step k (n -> n+1): qz[k] = (Re, Im) of Q Z(x_n); rz[k] the weighted
    rail functional at x_{n+1}; s_track[k] the track compliance at x_{n+1};
    z_e[k] the irregularity at x_{n+1}; z_next[k] = Z(x_{n+1}). Writes F, z_w,
    z_v, z_r(x_c) and rows[k] = (Re eta, Im eta, Z F) for the output product.
    """
    n_j = lam_re.shape[0]
    n_m = z_next.shape[1]
    f_prev = force_prev
    worst = 0
    pred = np.empty(4)
    s_wheel = veh_b1[1, 1]
    for k in range(force.shape[0]):
        zr_free = 0.0
        for j in range(n_j):
            er = lam_re[j] * eta_re[j] - lam_im[j] * eta_im[j] + qz[k, j] * f_prev
            ei = lam_re[j] * eta_im[j] + lam_im[j] * eta_re[j] + qz[k, n_j + j] * f_prev
            eta_re[j] = er
            eta_im[j] = ei
            zr_free += rz[k, j] * er - rz[k, n_j + j] * ei
        vehicle_predict(veh_a, veh_b0, veh_b1, veh_grav, veh_y, f_prev, pred)
        f_new, iters = solve_contact(pred[1] - zr_free - z_e[k], s_wheel + s_track[k], g)
        if iters < 0:
            worst = -1
        elif worst >= 0 and iters > worst:
            worst = iters
        for r in range(4):
            veh_y[r] = pred[r] - veh_b1[r, 1] * f_new
        force[k] = f_new
        z_w[k] = veh_y[1]
        z_v[k] = veh_y[0]
        z_r[k] = zr_free + s_track[k] * f_new
        for j in range(n_j):
            rows[k, j] = eta_re[j]
            rows[k, n_j + j] = eta_im[j]
        for h in range(n_m):
            rows[k, 2 * n_j + h] = z_next[k, h] * f_new
        f_prev = f_new
    return f_prev, worst
