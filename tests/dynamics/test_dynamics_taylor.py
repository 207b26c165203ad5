"""The Taylor-series contact shapes zeta = V^T Z(x) of a block against the direct sum."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from railldv.dynamics.taylor import (
    MAX_PHASE,
    MAX_TERMS,
    TAYLOR_TOLERANCE,
    block_end,
    block_shapes,
    taylor_terms,
)

LENGTH_M = 3.1448
SCALE = 0.0741


def _direct(x, basis):
    n_modes = basis.shape[0]
    h = np.arange(1, n_modes + 1)
    return SCALE * np.sin(np.pi * np.outer(x, h) / LENGTH_M) @ basis


def _taylor(x, basis):
    out = np.full((x.size, basis.shape[1]), np.nan)
    block_shapes(x, basis.shape[0], LENGTH_M, SCALE, basis, np.empty((MAX_TERMS, basis.shape[1])),
                 np.empty((x.size, MAX_TERMS)), out)
    return out


@settings(max_examples=60, deadline=None)
@given(n_modes=st.integers(1, 70), start=st.floats(0.0, LENGTH_M), fill=st.floats(0.0, 1.0),
       n_rows=st.integers(1, 600), seed=st.integers(0, 2**32 - 1))
def test_block_shapes_are_the_direct_sum_within_round_off(n_modes, start, fill, n_rows, seed):
    # the widest block allowed: its top harmonic spans up to 2 MAX_PHASE radians
    span = fill * 2 * MAX_PHASE * LENGTH_M / (math.pi * n_modes)
    x = start + np.linspace(0.0, span, n_rows)
    basis = np.random.default_rng(seed).standard_normal((n_modes, 8))
    exact = _direct(x, basis)
    # the reference's own arguments pi h x / l round at ~h eps; sum over |V| of the terms
    atol = 4e-16 * SCALE * np.abs(basis).sum(axis=0) * (n_modes + 4)
    assert np.all(np.abs(_taylor(x, basis) - exact) <= atol)


def test_a_wrong_sign_of_the_odd_derivatives_would_be_caught():
    """The check is sharp: the series about the block's centre differs at its ends."""
    n_modes = 25
    x = 1.1 + np.linspace(0.0, 2 * MAX_PHASE * LENGTH_M / (math.pi * n_modes), 513)
    basis = np.eye(n_modes)
    out = _taylor(x, basis)
    # the ends are a full MAX_PHASE from the centre: first-order error would be O(1)
    np.testing.assert_allclose(out, _direct(x, basis), rtol=0, atol=1e-15)
    assert np.max(np.abs(out[0] - out[-1])) > 0.05  # the block really spans the harmonics


def test_term_count_is_the_first_whose_lagrange_bound_is_met():
    for phase in (0.0, 1e-3, 0.1, 0.35, MAX_PHASE):
        n = taylor_terms(phase)
        assert phase**n / math.factorial(n) <= TAYLOR_TOLERANCE
        assert n == 1 or phase ** (n - 1) / math.factorial(n - 1) > TAYLOR_TOLERANCE
    assert taylor_terms(MAX_PHASE) <= MAX_TERMS


def test_fast_blocks_are_halved_until_their_span_fits():
    x = np.arange(0.0, 10.0, 1e-3)  # 1 mm steps: 512 steps span 0.51 m
    for n_modes in (5, 25, 62):
        stop = block_end(x, 0, 512, n_modes, LENGTH_M)
        assert n_modes * math.pi * (x[stop] - x[1]) <= 2 * MAX_PHASE * LENGTH_M
        longer = min(2 * stop, 512)
        assert stop == 512 or n_modes * math.pi * (x[longer] - x[1]) > 2 * MAX_PHASE * LENGTH_M
