"""Newmark-beta as an affine map, and its diagonalisation for the fast track recurrence.

For a linear system M a + C v + K u = f, one Newmark step (gamma, beta, dt),
with the accelerations eliminated through the equation of motion, is exactly

    y_{n+1} = A y_n + B0 f_n + B1 f_{n+1},     y = (u, v).

:func:`newmark_affine` builds (A, B0, B1). :func:`diagonalise` factors
A = W diag(lambda) W^-1 once; the track then advances as a diagonal complex
recurrence (see :mod:`railldv.dynamics.solver`). Only one eigenvalue of every
complex-conjugate pair is kept (weight 2 on its real part); real eigenvalues
keep weight 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railldv.errors import SimulationError

#: Largest accepted condition number of the (scaled) eigenvector matrix; round-off
#: in the recurrence grows with it (vtrack: 59, ballasted: 252).
MAX_EIGENVECTOR_CONDITION = 1e6


def newmark_affine(
    mass: np.ndarray,
    damping: np.ndarray,
    stiffness: np.ndarray,
    dt: float,
    gamma: float,
    beta: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B0, B1) of one Newmark step on y = (u, v).

    The step: a_n = M^-1 (f_n - C v_n - K u_n); predictors
    u~ = u_n + dt v_n + dt^2 (1/2 - beta) a_n, v~ = v_n + dt (1 - gamma) a_n;
    S a_{n+1} = f_{n+1} - C v~ - K u~ with S = M + gamma dt C + beta dt^2 K;
    u_{n+1} = u~ + beta dt^2 a_{n+1}, v_{n+1} = v~ + gamma dt a_{n+1}.
    """
    n = mass.shape[0]
    eye = np.eye(n)
    m_inv = np.linalg.inv(mass)
    kc = np.hstack([stiffness, damping])  # acts on (u, v)
    # a_n = -M^-1 [K C] y + M^-1 f_n
    acc_y = -m_inv @ kc
    pred_a = np.vstack([dt * dt * (0.5 - beta) * eye, dt * (1.0 - gamma) * eye])
    advance = np.block([[eye, dt * eye], [np.zeros((n, n)), eye]])
    t_y = advance + pred_a @ acc_y
    t_f = pred_a @ m_inv
    s_matrix = mass + gamma * dt * damping + beta * dt * dt * stiffness
    correct = np.vstack([beta * dt * dt * eye, gamma * dt * eye])  # E
    e_s_inv = correct @ np.linalg.inv(s_matrix)
    g = np.eye(2 * n) - e_s_inv @ kc
    return g @ t_y, g @ t_f, e_s_inv


@dataclass(frozen=True)
class Diagonalised:
    """A = W diag(eigenvalues) W^-1, keeping one eigenvalue of each conjugate pair.

    ``vectors`` (2n x J) and ``inverse_rows`` (J x 2n) are the kept columns of W
    and rows of W^-1; y = sum_j weight_j Re(vectors[:, j] xi_j).
    """

    eigenvalues: np.ndarray
    weights: np.ndarray
    vectors: np.ndarray
    inverse_rows: np.ndarray
    condition: float


def diagonalise(a: np.ndarray, scale: np.ndarray | None = None) -> Diagonalised:
    """Eigen-decompose the real matrix ``a``; ``scale`` (a diagonal D) balances the state.

    The decomposition is done on D A D^-1 (state in comparable units, which keeps
    the eigenvectors well conditioned) and mapped back. Raises
    :class:`SimulationError` if the eigenvectors are too ill-conditioned
    (a nearly defective A) for an accurate recurrence.
    """
    d = np.ones(a.shape[0]) if scale is None else np.asarray(scale, dtype=float)
    scaled = (d[:, None] * a) / d[None, :]
    lam, vec = np.linalg.eig(scaled)
    vec = vec / np.linalg.norm(vec, axis=0)
    condition = float(np.linalg.cond(vec))
    if not np.isfinite(condition) or condition > MAX_EIGENVECTOR_CONDITION:
        raise SimulationError(
            f"the Newmark step matrix is nearly defective (eigenvector condition "
            f"{condition:.3g}, e.g. a critically damped mode), so it cannot be diagonalised "
            "accurately; use the default structured integrator"
        )
    inv = np.linalg.inv(vec)
    tol = 1e-12 * max(1.0, float(np.max(np.abs(lam))))
    positive = lam.imag > tol
    real = np.abs(lam.imag) <= tol
    if 2 * int(positive.sum()) + int(real.sum()) != lam.size:
        raise SimulationError("eigenvalues of the Newmark step matrix are not in conjugate pairs")
    keep = positive | real
    weights = np.where(real[keep], 1.0, 2.0)
    vectors = vec[:, keep] / d[:, None]
    inverse_rows = inv[keep, :] * d[None, :]
    lam_kept = lam[keep].copy()
    # Real eigenvalues: drop round-off imaginary parts so their states stay real.
    lam_kept[real[keep]] = lam_kept[real[keep]].real
    return Diagonalised(lam_kept, weights, vectors, inverse_rows, condition)


def state_scale(mass: np.ndarray, stiffness: np.ndarray, dt: float) -> np.ndarray:
    """Diagonal D for (u, v): mass-normalise, and make dt * v comparable to u."""
    sqrt_m = np.sqrt(np.diag(mass))
    return np.concatenate([sqrt_m, sqrt_m * dt])
