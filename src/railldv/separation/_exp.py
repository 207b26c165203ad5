"""Numba kernel: exp of non-positive numbers, in loops the compiler vectorises.

Numba compiles ``math.exp`` to a call of the C library's exp, one sample at a time (the
pip builds of llvmlite have no SVML), where the spike-mixture smoother's posterior
(:func:`~railldv.separation.smoother._posterior`) takes one per sample and pass. Here
the argument is reduced as in Cody & Waite (1980), x = k ln 2 + r with |r| <= ln 2 / 2
and ln 2 in fdlibm's two parts; exp(r) is its Taylor polynomial of degree 13 (the
truncation, below 5e-18 relative, is under the rounding of the evaluation); 2^k is
built in the exponent bits of a float64 with no conversion to an integer (AVX2 has no
vector instruction for it). Every step is arithmetic on four samples at a time: the
posterior 1.7x faster at 720 samples (measured). Within 1 ulp of ``np.exp``
(tests/separation/test_smoother.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_LOG2E = 1.4426950408889634
# fdlibm's split of ln 2: _LN2_HI has its last 21 mantissa bits zero, so k _LN2_HI is
# exact for |k| < 2^21; _LN2_LO is ln 2 - _LN2_HI to double precision
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
#: k + _SHIFTER holds the integer k + 1023 in the low mantissa bits of a float64
_SHIFTER = 1023.0 + 1.5 * 2.0**52
#: Below this exp(x) is not a normal float (2^k with k < -1022): returned as 0.
LOWEST = -708.0


@njit(cache=True, fastmath={"contract"}, error_model="numpy", inline="always")
def exp_nonpositive(x, out, scratch):
    """out[i] = exp(x[i]) for x[i] <= 0 (0 below :data:`LOWEST`); ``out`` may be ``x``;
    ``scratch`` a float64 array as long (overwritten): inlined, so no allocation."""
    n = x.shape[0]
    for i in range(n):
        v = max(x[i], LOWEST)
        k = math.floor(v * _LOG2E + 0.5)
        r = (v - k * _LN2_HI) - k * _LN2_LO
        p = 1.0 / 6227020800.0  # 1/13!, then Horner down to 1/0!
        p = p * r + 1.0 / 479001600.0
        p = p * r + 1.0 / 39916800.0
        p = p * r + 1.0 / 3628800.0
        p = p * r + 1.0 / 362880.0
        p = p * r + 1.0 / 40320.0
        p = p * r + 1.0 / 5040.0
        p = p * r + 1.0 / 720.0
        p = p * r + 1.0 / 120.0
        p = p * r + 1.0 / 24.0
        p = p * r + 1.0 / 6.0
        p = p * r + 0.5
        p = p * r + 1.0
        p = p * r + 1.0
        scratch[i] = k + _SHIFTER
        out[i] = p if x[i] >= LOWEST else 0.0
    bits = scratch.view(np.int64)
    for i in range(n):  # k + 1023 (1 to 1023 here) into the exponent field: 2^k
        bits[i] = bits[i] << 52
    for i in range(n):
        out[i] *= scratch[i]
