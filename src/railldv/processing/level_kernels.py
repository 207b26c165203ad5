"""numba kernels of the per-sleeper band levels (:mod:`railldv.processing.sleeper_levels`).

A sleeper's stretch is a few thousand decimated samples through four short band-passes:
``scipy.signal.sosfilt``'s checks and reshapes cost more than its filtering there
(about 0.3 ms a call, 4 640 calls on the bench recording). :func:`zero_phase_filter`
runs the same recursion as scipy's compiled ``_sosfilt`` (transposed direct form II,
each product and sum in the same order, no fast-math), so its output is the same to the
last bit (tests/processing/test_sleeper_levels.py compares them).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _sosfilt_in_place(sos, x, zi):
    """scipy's ``_sosfilt`` of one signal: ``x`` filtered in place from the state ``zi``
    (n_sections, 2), which is overwritten."""
    n_sections = sos.shape[0]
    for n in range(x.size):
        x_cur = x[n]
        for s in range(n_sections):
            x_new = sos[s, 0] * x_cur + zi[s, 0]
            zi[s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + zi[s, 1]
            zi[s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
            x_cur = x_new
        x[n] = x_cur


@njit(cache=True)
def zero_phase_filter(sos, zi, x, edge):
    """``sosfiltfilt`` as :func:`railldv.processing.sleeper_levels.zero_phase` computes it:
    odd extension of ``edge`` samples, forwards from ``zi * ext[0]``, backwards from
    ``zi * y[0]`` of the reversed output. ``x`` needs more than ``edge`` samples (as
    sosfiltfilt's padding does)."""
    n = x.size
    if n <= edge:
        raise ValueError("zero_phase_filter: the signal must be longer than the edge")
    ext = np.empty(n + 2 * edge)
    for i in range(edge):
        ext[i] = 2 * x[0] - x[edge - i]
        ext[n + edge + i] = 2 * x[n - 1] - x[n - 2 - i]
    ext[edge:edge + n] = x
    state = zi * ext[0]
    _sosfilt_in_place(sos, ext, state)
    y = ext[::-1].copy()
    state = zi * y[0]
    _sosfilt_in_place(sos, y, state)
    return y[::-1][edge:edge + n].copy()
