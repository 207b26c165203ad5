"""The contact point in the rail coordinates, zeta(x) = V^T Z(x), over a block by Taylor series.

Over a block of steps the contact positions x_k lie within a short span around a centre
x_c, so with theta = pi x_c / l and t_k = pi (x_k - x_c) / l = tau u_k (|u_k| <= 1),

    sin((h+1)(theta + t)) = sum_p ((h+1) tau u)^p / p! sin((h+1) theta + p pi / 2),

and zeta_j(x_k) = sum_p c_pj u_k^p with c_p = V^T (scale (h+1)^p tau^p / p!
sin((h+1) theta + p pi / 2))_h: one small product per block for the coefficients, then
a Horner evaluation of n_t terms per row instead of the n_m x n_m product and n_m sines
of every row (``ballasted``: 11-21 terms against 62 modes). The series is cut where its
Lagrange remainder, phi^n_t / n_t! with phi = n_m tau the top harmonic's half-span, is
below :data:`TAYLOR_TOLERANCE` of each term's scale (below the round-off of the sines it
replaces); blocks are kept to phi <= :data:`MAX_PHASE` so that n_t stays small.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Reassociation/contraction only (as railldv.dynamics.kernels): NaN and inf keep their meaning.
_FAST = {"nsz", "arcp", "contract", "reassoc"}

#: The truncated terms' bound, relative to the scale of each harmonic's term (2^-56).
TAYLOR_TOLERANCE = 2.0**-56
#: Largest half-span of a block in radians of the top harmonic (then n_t <= 19).
MAX_PHASE = 1.0
#: Rows of the coefficient scratch array (n_t never exceeds it while phi <= MAX_PHASE).
MAX_TERMS = 24


@njit(cache=True)
def taylor_terms(phase):
    """n, the fewest terms p = 0..n-1 whose remainder bound phase^n / n! <= TAYLOR_TOLERANCE."""
    bound = 1.0
    n = 0
    while bound > TAYLOR_TOLERANCE and n < MAX_TERMS:
        n += 1
        bound *= phase / n
    return n


@njit(cache=True)
def block_end(x, start, stop, n_modes, length):
    """The block start..stop shortened (halved) until its positions x[start+1..stop] span at most
    2 MAX_PHASE radians of the top harmonic."""
    widest = 2 * MAX_PHASE * length / (n_modes * math.pi)
    while stop > start + 1 and x[stop] - x[start + 1] > widest:
        stop = start + (stop - start) // 2
    return stop


@njit(cache=True, fastmath=_FAST)
def block_shapes(x, n_modes, length, scale, basis, coeff, powers, zeta):
    """zeta[k, :] = V^T Z(x[k]) (``basis``: V, n_m x mp) for the positions x of one block.

    ``coeff`` (:data:`MAX_TERMS` x mp) and ``powers`` (n x MAX_TERMS) are scratch; the
    series is evaluated as one BLAS product powers @ coeff. x spans at most
    2 MAX_PHASE l / (pi n_m) (:func:`block_end`).
    """
    n = x.shape[0]
    mp = basis.shape[1]
    centre = 0.5 * (x[0] + x[n - 1])
    half = 0.5 * math.pi * abs(x[n - 1] - x[0]) / length
    tau = half if half > 0.0 else 1.0
    n_terms = taylor_terms(n_modes * half)
    for p in range(n_terms):
        for j in range(mp):
            coeff[p, j] = 0.0
    for h in range(n_modes):
        angle = (h + 1) * math.pi * centre / length
        s = math.sin(angle)
        c = math.cos(angle)
        growth = (h + 1) * tau
        term = scale
        for p in range(n_terms):
            quarter = p % 4  # d^p/dt^p sin: sin, cos, -sin, -cos
            trig = s if quarter == 0 else c if quarter == 1 else -s if quarter == 2 else -c
            weight = term * trig
            for j in range(mp):
                coeff[p, j] += weight * basis[h, j]
            term *= growth / (p + 1)
    for k in range(n):  # powers[k, p] = u_k^p
        u = math.pi * (x[k] - centre) / (length * tau)
        power = 1.0
        for p in range(n_terms):
            powers[k, p] = power
            power *= u
    np.dot(powers[:n, :n_terms], coeff[:n_terms], zeta)
