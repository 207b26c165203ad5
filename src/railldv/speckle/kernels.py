"""numba kernels of the speckle simulator: the moving box sum and the resampler."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Steps between exact restarts of the sliding sum. Restarts sit at absolute step numbers
# (multiples of this), so the field at a step does not depend on where a run starts.
RESTART_STEPS = 256


@njit(cache=True)
def first_restart(j0):
    """The exact restart at or before step ``j0`` that a sliding sum from j0 starts at."""
    return (j0 // RESTART_STEPS) * RESTART_STEPS


@njit(cache=True)
def _window_exact(column_sums, first_column, m, d_m, j):
    """Box sum over cells j ... j + d_m - 1, as overlap-weighted speckle columns."""
    s_lo = j // m
    s_hi = (j + d_m - 1) // m
    acc = 0.0 + 0.0j
    for s in range(s_lo, s_hi + 1):
        lo = max(s * m, j)
        hi = min((s + 1) * m, j + d_m)
        acc += (hi - lo) * column_sums[s - first_column]
    return acc


@njit(cache=True)
def _slide(column_sums, first_column, m, d_m, j0, n_steps, out_field, out_delta):
    """Field at steps j0 ... j0 + n_steps - 1 into ``out_field`` (if it has that size) and
    the wrapped phase increments theta_M(j) - theta_M(j - 1), j > j0, into ``out_delta``.

    The sum restarts exactly at every multiple of RESTART_STEPS (also before j0), so the
    field at step j is the same number whatever j0 is. Cell column c belongs to speckle
    column c // m; the entering (j + d_m - 1) and leaving (j - 1) cells are tracked as
    (column, cell within column) pairs.
    """
    start = first_restart(j0)
    last = (j0 + n_steps + d_m - 2) // m  # cells up to j0 + n_steps - 1 + d_m - 1
    if start // m < first_column or last >= first_column + column_sums.size:
        raise ValueError("the pattern does not cover the detector's path")
    keep_field = out_field.size == n_steps
    half_pi = 0.5 * math.pi
    w = 0.0 + 0.0j
    s_in = r_in = s_out = r_out = 0
    for j in range(start, j0 + n_steps):
        if j % RESTART_STEPS == 0:
            w_new = _window_exact(column_sums, first_column, m, d_m, j)
            c_in = j + d_m
            s_in = c_in // m
            r_in = c_in - s_in * m
            s_out = j // m
            r_out = j - s_out * m
        else:
            w_new = w + column_sums[s_in - first_column] - column_sums[s_out - first_column]
            r_in += 1
            if r_in == m:
                r_in = 0
                s_in += 1
            r_out += 1
            if r_out == m:
                r_out = 0
                s_out += 1
        i = j - j0
        if keep_field and i >= 0:
            out_field[i] = w_new
        if i > 0:
            # angle of w_new / w: the increment without forming theta_M itself
            prod = w_new * w.conjugate()
            d = math.atan2(prod.imag, prod.real)
            # Eq. 8 is an arctan: theta_M is defined modulo pi -> wrap into [-pi/2, pi/2)
            if d >= half_pi:
                d -= math.pi
            elif d < -half_pi:
                d += math.pi
            out_delta[i - 1] = d
        w = w_new


@njit(cache=True)
def detector_field(column_sums, first_column, m, d_m, j0, n_steps):
    """Complex field on the photodetector at steps j0 ... j0 + n_steps - 1.

    ``column_sums[s - first_column]`` is the field of one grid-cell column of speckle
    column s summed over the detector rows. The detector at step j covers cell columns
    j ... j + d_m - 1, so the field is a sliding window along: it gains the column
    entering and loses the column leaving. The window is recomputed exactly (at most
    ceil(d_m / m) + 1 terms) every RESTART_STEPS steps, so rounding cannot accumulate
    over long patterns.
    """
    field = np.empty(n_steps, np.complex128)
    delta = np.empty(max(n_steps - 1, 0))
    _slide(column_sums, first_column, m, d_m, j0, n_steps, field, delta)
    return field


@njit(cache=True)
def phase_increments(column_sums, first_column, m, d_m, j0, n_steps):
    """Delta theta_M(j) for j = j0 + 1 ... j0 + n_steps - 1, wrapped into [-pi/2, pi/2).

    The same sliding sum as :func:`detector_field` without storing the field.
    """
    delta = np.empty(max(n_steps - 1, 0))
    _slide(column_sums, first_column, m, d_m, j0, n_steps, np.empty(0, np.complex128), delta)
    return delta


@njit(cache=True)
def resample_at(x, t0_s, dt_s, t_out_s, half_width_s, table, gain):
    """y(t_k) = gain * dt * sum_j g(t_k - t_j) x_j with g tabulated on |t| / half_width.

    ``x`` is sampled at t_j = t0_s + j dt_s; ``table`` holds g on [0, 1] (uniform grid,
    linearly interpolated); g is 0 beyond ``half_width_s``. The caller guarantees that
    every window lies inside ``x``.
    """
    n_tab = table.size - 1
    to_table = n_tab / half_width_s
    step = dt_s * to_table  # table positions per internal sample
    reach = half_width_s / dt_s
    out = np.empty(t_out_s.size)
    for k in range(t_out_s.size):
        u = (t_out_s[k] - t0_s) / dt_s
        j_mid = math.floor(u)
        j_lo = max(math.ceil(u - reach), 0)
        j_hi = min(math.floor(u + reach), x.size - 1)
        acc = 0.0
        # left half: t_j <= t_k, table position falls as j rises
        pos = (u - j_lo) * step
        for j in range(j_lo, min(j_mid, j_hi) + 1):
            i = int(pos)
            if i < n_tab:
                acc += x[j] * (table[i] + (pos - i) * (table[i + 1] - table[i]))
            pos -= step
        # right half: t_j > t_k
        pos = (j_mid + 1 - u) * step
        for j in range(max(j_mid + 1, j_lo), j_hi + 1):
            i = int(pos)
            if i < n_tab:
                acc += x[j] * (table[i] + (pos - i) * (table[i + 1] - table[i]))
            pos += step
        out[k] = acc * dt_s * gain
    return out
