"""The rotation kernel of the mode shapes against sin() evaluated row by row."""

from __future__ import annotations

import math

import numpy as np

from railldv.dynamics.kernels import RESYNC_ROWS, mode_shape_rows

LENGTH_M = 3.1448
SCALE = 0.0741


def _rows(x: np.ndarray, n_modes: int) -> np.ndarray:
    out = np.full((x.size, n_modes), np.nan)
    mode_shape_rows(x, n_modes, LENGTH_M, SCALE, out)
    return out


def test_rows_are_the_sines_within_the_documented_round_off():
    # 1001 rows: the last row (1000) is not a multiple of RESYNC_ROWS
    x = np.linspace(0.21, 2.93, 1001)
    n_modes = 40
    out = _rows(x, n_modes)
    h = np.arange(1, n_modes + 1)
    exact = SCALE * np.sin(np.pi * np.outer(x, h) / LENGTH_M)
    # the docstring promises ~(32 + n_m) eps of drift between exact rows; the reference's own
    # argument pi h x / l (up to ~120) rounds at ~60 eps
    np.testing.assert_allclose(out, exact, rtol=0, atol=1e-13 * SCALE)


def test_every_resync_row_and_the_last_row_are_evaluated_not_rotated():
    """Rows 0, 32, 64, ... and the last take sin(pi x_k / l) itself (no drift at the end)."""
    x = np.linspace(0.21, 2.93, 1001)
    out = _rows(x, 3)
    for k in [*range(0, x.size, RESYNC_ROWS), x.size - 1]:
        assert out[k, 0] == SCALE * math.sin(math.pi * x[k] / LENGTH_M), k


def test_one_and_two_positions():
    for x in (np.array([1.3]), np.array([0.4, 2.2])):
        h = np.arange(1, 6)
        np.testing.assert_allclose(_rows(x, 5), SCALE * np.sin(np.pi * np.outer(x, h) / LENGTH_M),
                                   rtol=0, atol=1e-15)
