"""The production integrator: Newmark-beta in physical coordinates, using the track's structure.

The track's Newmark step in acceleration form is S a_{n+1} = f_{n+1} - K u~ - C v~
(S = M + gamma dt C + beta dt^2 K; u~, v~ the Newmark predictors). The rail modes
q and the sleepers z are coupled only through the pads at the sleepers,
Zs = Z(x_s), so with the pad force p = k_r (Zs u~_q - u~_z) + c_r (Zs v~_q - v~_z):

    K u~ + C v~ = (Omega u~_q + Zs^T p,  -p + k_s u~_z + c_s v~_z),
    S = [[I + beta dt^2 Omega + Zs^T Sigma Zs, -Zs^T Sigma], [-Sigma Zs, D]],

with Sigma = diag(gamma dt c_r + beta dt^2 k_r) and D diagonal. Eliminating the
sleepers (block Gauss elimination, exact) leaves
T = I + beta dt^2 Omega + Zs^T (Sigma - Sigma^2 D^-1) Zs on the modes; with
r_z = p - k_s u~_z - c_s v~_z and w = Sigma D^-1 r_z - p,

    a_q = T^-1 (-Omega u~_q + Zs^T w) + F T^-1 Z(x_{n+1}),
    a_z = D^-1 (r_z + Sigma Zs a_q).

One step is therefore two small matrix-vector products (n_m x (n_m + n_s), then
Zs) plus O(n) work: the rail at the sleepers (Zs u_q, Zs v_q, Zs a_q) is carried
along by the same linear Newmark updates instead of being recomputed, and the
response to a unit contact force, (T^-1 Z, Zs T^-1 Z)(x_{n+1}), is computed for a
block of steps by one BLAS product (the positions are known in advance). This
is the textbook Newmark step rearranged, not an approximation; the tests compare
it with :mod:`railldv.oracles.dynamics` and :mod:`railldv.dynamics.modal`. It
was measured about twice as fast as the modal recurrence (``railldv bench
dynamics``), whose per-step projections in and out of modal space cost more.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from railldv.dynamics.kernels import mode_shape_rows, newmark_block
from railldv.dynamics.model import StaticState, TrackModel, VehicleModel
from railldv.dynamics.newmark import newmark_affine
from railldv.errors import SimulationError

#: Steps per block of the BLAS stages (measured: 512 beats 1024-4096, the blocks stay in L2).
BLOCK_STEPS = 512
#: Track vectors are zero-padded to a multiple of this length (so the loops vectorise).
PAD_TO = 32

ProgressCallback = Callable[[int, int], None]


@dataclass(frozen=True)
class VehicleOperator:
    """The quarter vehicle's own Newmark step y_{n+1} = a y_n + b0 f_n + b1 f_{n+1}."""

    a: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    gravity: np.ndarray
    hertz_coefficient: float


def build_vehicle_operator(vehicle: VehicleModel, dt: float, gamma: float, beta: float):
    """Not diagonalised: out of contact the vehicle has a rigid-body mode."""
    a, b0, b1 = newmark_affine(vehicle.mass, vehicle.damping, vehicle.stiffness, dt, gamma, beta)
    return VehicleOperator(a, b0, b1, vehicle.gravity_force, vehicle.hertz_coefficient)


@dataclass
class Integration:
    """Integrator output on the time base n = 0..N (per-sleeper arrays: recorded sleepers)."""

    contact_force: np.ndarray
    wheel_displacement: np.ndarray
    vehicle_displacement: np.ndarray
    rail_displacement_contact: np.ndarray
    sleeper_displacement: np.ndarray
    sleeper_velocity: np.ndarray
    rail_displacement: np.ndarray
    ldv_velocity: np.ndarray
    max_contact_iterations: int


def empty_integration(n_t: int, n_rec: int) -> Integration:
    """Preallocated output arrays."""
    return Integration(
        *(np.empty(n_t) for _ in range(4)),
        *(np.empty((n_t, n_rec)) for _ in range(3)),
        np.empty(n_t),
        0,
    )


def record_initial(out: Integration, track: TrackModel, static: StaticState, x0: float,
                   recorded: np.ndarray, ldv_sleeper0: int) -> None:
    """Row 0 of the outputs: the static state."""
    nm = track.n_modes
    u = static.track_displacement
    out.contact_force[0] = static.contact_force_n
    out.vehicle_displacement[0], out.wheel_displacement[0] = static.vehicle_displacement
    out.rail_displacement_contact[0] = (track.shapes(np.array([x0]))[0] @ u[:nm]
                                        + track.contact_residual_m_per_n * static.contact_force_n)
    out.sleeper_displacement[0] = u[nm + recorded]
    out.sleeper_velocity[0] = 0.0
    out.rail_displacement[0] = (track.sleeper_shapes @ u[:nm])[recorded]
    out.ldv_velocity[0] = 0.0 if ldv_sleeper0 >= 0 else np.nan


def padded(n: int) -> int:
    """``n`` rounded up to a multiple of :data:`PAD_TO`."""
    return -(-n // PAD_TO) * PAD_TO


@dataclass(frozen=True)
class TrackStepOperator:
    """Matrices of the structured Newmark step (see the module docstring), zero-padded:
    rail modes to ``mp`` and sleepers to ``sp`` entries."""

    top: np.ndarray  # (n_m rounded up to 4, mp + sp): (u~_q, w) -> T^-1 (-Omega u~_q + Zs^T w)
    contact_response: np.ndarray  # (mp, mp + sp): Z -> (T^-1 Z, Zs T^-1 Z), as rows
    sleeper_shapes: np.ndarray  # Zs (sp, mp)
    supports: np.ndarray  # (9, sp) rows k_r, c_r, k_s, c_s, sigma, 1/D, unilateral k_s, c_s, gap
    coef: np.ndarray  # dt, dt^2 (1/2 - beta), dt (1 - gamma), beta dt^2, gamma dt, s_res
    n_modes: int
    n_sleepers: int

    @property
    def mp(self) -> int:
        return self.contact_response.shape[0]

    def pad_state(self, u: np.ndarray) -> np.ndarray:
        """Track vector (modes, sleepers) in the padded layout."""
        out = np.zeros(self.top.shape[1])
        out[: self.n_modes] = u[: self.n_modes]
        out[self.mp : self.mp + self.n_sleepers] = u[self.n_modes :]
        return out


def build_track_step(track: TrackModel, dt: float, gamma: float, beta: float):
    """Form T^-1 and the step's matrix for this track and time step."""
    nm, ns = track.n_modes, track.sleeper_positions_m.size
    mp, sp = padded(nm), padded(ns)
    # Unilateral (voided) supports stay out of the implicit operator: the kernel adds their
    # force at the predictor, explicit, which is stable while dt sqrt(k_s / m_s) << 2.
    uni = track.supports.unilateral
    sup = track.supports.open_supports()
    k_r, c_r = sup.rail_pad_stiffness_n_per_m, sup.rail_pad_damping_n_s_per_m
    k_s, c_s = sup.sleeper_pad_stiffness_n_per_m, sup.sleeper_pad_damping_n_s_per_m
    cb, cg = beta * dt * dt, gamma * dt
    sigma = cg * c_r + cb * k_r
    d = track.sleeper_mass_kg + cg * (c_r + c_s) + cb * (k_r + k_s)
    zs = track.sleeper_shapes
    omega2 = track.modal_stiffness
    modal_mass = np.ones(nm) if track.modal_mass is None else track.modal_mass
    t = np.diag(modal_mass + cb * omega2) + zs.T @ ((sigma - sigma * sigma / d)[:, None] * zs)
    t_inv = np.linalg.inv(t)
    t_inv = 0.5 * (t_inv + t_inv.T)  # T is symmetric: remove round-off asymmetry
    # product rows only up to a multiple of 4 (the kernel sums four rows at a time)
    top = np.zeros((-(-nm // 4) * 4, mp + sp))
    top[:nm, :nm] = -t_inv * omega2[None, :]
    top[:nm, mp : mp + ns] = t_inv @ zs.T
    t_pad = np.zeros((mp, mp))
    t_pad[:nm, :nm] = t_inv
    zs_pad = np.zeros((sp, mp))
    zs_pad[:ns, :nm] = zs
    closed = track.supports
    supports = np.zeros((9, sp))
    supports[:6, :ns] = np.vstack([k_r, c_r, k_s, c_s, sigma, 1.0 / d])
    supports[6, :ns] = np.where(uni, closed.sleeper_pad_stiffness_n_per_m, 0.0)
    supports[7, :ns] = np.where(uni, closed.sleeper_pad_damping_n_s_per_m, 0.0)
    if uni.any():
        supports[8, :ns] = np.where(uni, closed.support_gap_m, 0.0)
    return TrackStepOperator(
        top=top,
        contact_response=np.ascontiguousarray(np.hstack([t_pad, t_pad @ zs_pad.T])),
        sleeper_shapes=zs_pad,
        supports=supports,
        coef=np.array([dt, dt * dt * (0.5 - beta), dt * (1.0 - gamma), cb, cg,
                       track.contact_residual_m_per_n]),
        n_modes=nm,
        n_sleepers=ns,
    )


def integrate(
    track: TrackModel,
    step: TrackStepOperator,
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
    """Integrate from the static state over the contact positions ``x_contact`` (n_t,).

    ``irregularity`` is z_e at each position, ``recorded`` the sleepers whose
    response is stored, ``ldv_sleeper`` the sleeper under the LDV spot (-1: none).
    """
    nm, mp = track.n_modes, step.mp
    n_t, n_steps = x_contact.size, x_contact.size - 1
    out = empty_integration(n_t, recorded.size)
    record_initial(out, track, static, float(x_contact[0]), recorded, int(ldv_sleeper[0]))

    zs = step.sleeper_shapes
    zs_rows = zs[: -(-step.n_sleepers // 4) * 4]  # rows of Zs the kernel's product needs
    f0 = track.load_vector(float(x_contact[0])) * static.contact_force_n
    u0 = static.track_displacement
    residual = f0 - track.stiffness @ u0
    if track.supports.unilateral.any():  # closed voided supports push up on their sleepers
        gap = step.supports[8, : step.n_sleepers]
        closing = u0[nm:] - gap
        residual[nm:] -= np.where(closing > 0, step.supports[6, : step.n_sleepers] * closing, 0)
    state = np.vstack([
        step.pad_state(u0),
        np.zeros(step.top.shape[1]),
        step.pad_state(np.linalg.solve(track.mass, residual)),
    ])
    proj = np.empty((3, zs.shape[0]))
    xbuf = np.zeros(step.top.shape[1])
    aq_free, pa_free = np.zeros(mp), np.zeros(zs.shape[0])
    veh_y = np.array([*static.vehicle_displacement, 0.0, 0.0])

    nb_max = min(block_steps, max(n_steps, 1))
    z_block = np.zeros((nb_max + 1, mp))
    gz = np.empty((nb_max, step.contact_response.shape[1]))
    f_prev, worst = float(static.contact_force_n), 0
    for start in range(0, n_steps, block_steps):
        stop = min(start + block_steps, n_steps)
        nb = stop - start
        zb = z_block[: nb + 1]
        mode_shape_rows(x_contact[start : stop + 1], nm, track.length_m, track.mode_scale, zb)
        # only the first n_m columns of Z are nonzero (BLAS reads the strided view)
        np.dot(zb[1:, :nm], step.contact_response[:nm], out=gz[:nb])
        # re-project the rail onto the sleepers exactly once per block (no drift)
        np.dot(state[:, :mp], zs.T, out=proj)
        sl = slice(start + 1, stop + 1)
        f_prev, w = newmark_block(
            step.top, zs_rows, step.supports, step.coef, state, proj, xbuf, aq_free, pa_free,
            zb[1:], gz[:nb], irregularity[sl], ldv_sleeper[sl],
            vehicle_op.a, vehicle_op.b0, vehicle_op.b1, vehicle_op.gravity, veh_y, f_prev,
            vehicle_op.hertz_coefficient,
            out.contact_force[sl], out.wheel_displacement[sl], out.vehicle_displacement[sl],
            out.rail_displacement_contact[sl], recorded, out.sleeper_displacement[sl],
            out.sleeper_velocity[sl], out.rail_displacement[sl], out.ldv_velocity[sl],
        )
        check_block(w, f_prev, state, x_contact[stop])
        worst = max(worst, w)
        if progress is not None:
            progress(stop, n_steps)
    out.max_contact_iterations = worst
    return out


def check_block(worst: int, force: float, state: np.ndarray, x_m: float) -> None:
    """Raise SimulationError if a contact solve failed or the state became non-finite."""
    if worst < 0:
        raise SimulationError(f"the Hertz contact solve did not converge near x = {x_m:.6g} m")
    if not (np.isfinite(force) and np.isfinite(state).all()):
        raise SimulationError(
            f"the simulation became non-finite near x = {x_m:.6g} m; "
            "reduce simulation.time_step_s"
        )
