"""The production integrator: Newmark-beta using the track's structure.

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

The rail modes are then changed to coordinates in which T and Omega are both
diagonal: T = diag(mu) + beta dt^2 Omega + ... is symmetric positive definite, so a V
exists with V^T T V = I and V^T Omega V = diag(lambda) (Cholesky of T, then a
symmetric eigenproblem; :func:`simultaneous_basis`). With q = V eta, G = Zs V and
zeta(x) = V^T Z(x), multiplying the first line by V^T gives

    a_eta = -lambda eta~ + G^T w + F zeta(x_{n+1}),   Zs a_q = G a_eta,

so each rail coordinate's free acceleration is its own (no n_m x n_m product) and one
step is two products, G^T w and G a_eta (n_s x n_m each), plus O(n) work. The rail at
the sleepers (G u, G v, G a) is carried along by the same linear Newmark updates
instead of being recomputed (re-projected once per block), and zeta at the contact
positions of a block of steps (known in advance) is a Taylor series about the block's
centre, cut below round-off (:mod:`railldv.dynamics.taylor`), evaluated as one small
BLAS product inside the same compiled loop over the blocks. The contact point's
displacement is zeta . eta, its compliance beta dt^2 |zeta|^2. This is the textbook
Newmark step rearranged, not an approximation; the tests compare it with
:mod:`railldv.oracles.dynamics`, the bench's dense numba baseline and
:mod:`railldv.dynamics.modal`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from railldv.dynamics.kernels import CONTACT_FAILED, newmark_pass
from railldv.dynamics.model import StaticState, TrackModel, VehicleModel
from railldv.dynamics.newmark import newmark_affine
from railldv.dynamics.outputs import output_arrays
from railldv.dynamics.taylor import MAX_TERMS
from railldv.errors import SimulationError

#: Steps per block at most (measured with the former per-row shapes: 512 beat 1024-4096, the
#: blocks stay in L2); a fast pass takes shorter blocks (railldv.dynamics.taylor.block_end).
BLOCK_STEPS = 512
#: With a progress callback, blocks per compiled call (the callback runs between calls).
PROGRESS_BLOCKS = 8
#: Track vectors are zero-padded to a multiple of this length (the kernel's products take
#: four rows at a time).
PAD_TO = 4
#: The rail coordinates (the products' inner loops) are padded to a multiple of this: the
#: vectorised loops then have no scalar remainder (measured 30-45 ns a step less on vtrack,
#: 25 modes to 32 rather than 28; padding the sleepers too was measured slower).
PAD_MODES_TO = 8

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
    """Preallocated output arrays (one buffer, reused when the last pass's is let go:
    :mod:`railldv.dynamics.outputs`)."""
    return Integration(*output_arrays([(n_t,)] * 4 + [(n_t, n_rec)] * 3 + [(n_t,)]), 0)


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


def padded(n: int, multiple: int = PAD_TO) -> int:
    """``n`` rounded up to a multiple of ``multiple``."""
    return -(-n // multiple) * multiple


@dataclass(frozen=True)
class TrackStepOperator:
    """Matrices of the structured Newmark step (see the module docstring), zero-padded:
    rail coordinates to ``mp`` and sleepers to ``sp`` entries."""

    basis: np.ndarray  # V (n_m, n_m): q = V eta, V^T T V = I, V^T Omega V = diag(lam)
    basis_inverse: np.ndarray  # V^-1 = V^T T (n_m, n_m)
    lam: np.ndarray  # (mp,)
    coupling: np.ndarray  # G = Zs V (sp, mp)
    supports: np.ndarray  # (9, sp) rows k_r, c_r, k_s, c_s, sigma, 1/D, unilateral k_s, c_s, gap
    coef: np.ndarray  # dt, dt^2 (1/2 - beta), dt (1 - gamma), beta dt^2, gamma dt, s_res
    n_modes: int
    n_sleepers: int

    @property
    def mp(self) -> int:
        return self.lam.shape[0]

    @property
    def sp(self) -> int:
        return self.supports.shape[1]

    def pad_state(self, u: np.ndarray) -> np.ndarray:
        """Track vector (q, sleepers) as (eta, sleepers) in the padded layout."""
        out = np.zeros(self.mp + self.sp)
        out[: self.n_modes] = self.basis_inverse @ u[: self.n_modes]
        out[self.mp : self.mp + self.n_sleepers] = u[self.n_modes :]
        return out


def simultaneous_basis(t: np.ndarray, omega2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V, lam) with V^T T V = I and V^T diag(omega2) V = diag(lam), T symmetric positive.

    With T = L L^T: the eigenvectors W of L^-1 diag(omega2) L^-T give V = L^-T W.
    """
    l_inv = np.linalg.inv(np.linalg.cholesky(t))
    c = (l_inv * omega2[None, :]) @ l_inv.T
    lam, w = np.linalg.eigh(0.5 * (c + c.T))
    return l_inv.T @ w, lam


def build_track_step(track: TrackModel, dt: float, gamma: float, beta: float):
    """Form the step's basis V, G = Zs V and the support rows for this track and dt."""
    nm, ns = track.n_modes, track.sleeper_positions_m.size
    mp, sp = padded(nm, PAD_MODES_TO), padded(ns)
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
    basis, lam = simultaneous_basis(t, omega2)
    lam_pad = np.zeros(mp)
    lam_pad[:nm] = lam
    coupling = np.zeros((sp, mp))
    coupling[:ns, :nm] = zs @ basis
    closed = track.supports
    supports = np.zeros((9, sp))
    supports[:6, :ns] = np.vstack([k_r, c_r, k_s, c_s, sigma, 1.0 / d])
    supports[6, :ns] = np.where(uni, closed.sleeper_pad_stiffness_n_per_m, 0.0)
    supports[7, :ns] = np.where(uni, closed.sleeper_pad_damping_n_s_per_m, 0.0)
    if uni.any():
        supports[8, :ns] = np.where(uni, closed.support_gap_m, 0.0)
    return TrackStepOperator(
        basis=basis,
        basis_inverse=basis.T @ t,
        lam=lam_pad,
        coupling=coupling,
        supports=supports,
        coef=np.array([dt, dt * dt * (0.5 - beta), dt * (1.0 - gamma), cb, cg,
                       track.contact_residual_m_per_n]),
        n_modes=nm,
        n_sleepers=ns,
    )


def initial_state(track: TrackModel, step: TrackStepOperator, static: StaticState,
                  x0: float) -> np.ndarray:
    """Rows u, v, a of the padded track state at rest in static equilibrium at ``x0``."""
    nm = track.n_modes
    f0 = track.load_vector(x0) * static.contact_force_n
    u0 = static.track_displacement
    residual = f0 - track.stiffness @ u0
    if track.supports.unilateral.any():  # closed voided supports push up on their sleepers
        gap = step.supports[8, : step.n_sleepers]
        closing = u0[nm:] - gap
        residual[nm:] -= np.where(closing > 0, step.supports[6, : step.n_sleepers] * closing, 0)
    return np.vstack([step.pad_state(u0), np.zeros(step.mp + step.sp),
                      step.pad_state(np.linalg.solve(track.mass, residual))])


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
    Without ``progress`` the whole pass is one compiled call; with it, one call per
    :data:`PROGRESS_BLOCKS` blocks, reported after each.
    """
    nm, mp, sp = track.n_modes, step.mp, step.sp
    n_t, n_steps = x_contact.size, x_contact.size - 1
    out = empty_integration(n_t, recorded.size)
    record_initial(out, track, static, float(x_contact[0]), recorded, int(ldv_sleeper[0]))
    state = initial_state(track, step, static, float(x_contact[0]))
    nb_max = min(block_steps, max(n_steps, 1))
    basis_cols = np.zeros((nm, mp))  # V with zero columns up to mp
    basis_cols[:, :nm] = step.basis
    # scratch of the block's Taylor coefficients, powers and contact shapes zeta, then
    # the step's matrices and state, proj and the vectors r, w, r_z, pa
    work = (np.empty((MAX_TERMS, mp)), np.empty((nb_max, MAX_TERMS)), np.empty((nb_max, mp)),
            step.lam, step.coupling, step.supports, step.coef, state, np.empty((3, sp)),
            *(np.zeros(n) for n in (mp, sp, sp, sp)))
    veh_y = np.array([*static.vehicle_displacement, 0.0, 0.0])
    outputs = (out.contact_force, out.wheel_displacement, out.vehicle_displacement,
               out.rail_displacement_contact, recorded, out.sleeper_displacement,
               out.sleeper_velocity, out.rail_displacement, out.ldv_velocity)
    chunk = n_steps if progress is None else PROGRESS_BLOCKS * block_steps
    f_prev, worst = float(static.contact_force_n), 0
    for first in range(0, n_steps, max(chunk, 1)):
        last = min(first + chunk, n_steps)
        f_prev, iters, reached, failure = newmark_pass(
            x_contact, first, last, block_steps, nm, track.length_m, track.mode_scale,
            basis_cols, *work, irregularity, ldv_sleeper,
            vehicle_op.a, vehicle_op.b0, vehicle_op.b1, vehicle_op.gravity, veh_y, f_prev,
            vehicle_op.hertz_coefficient, *outputs,
        )
        worst = max(worst, iters)
        check_block(-1 if failure == CONTACT_FAILED else worst, f_prev, state,
                    x_contact[reached])
        if progress is not None:
            progress(last, n_steps)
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
