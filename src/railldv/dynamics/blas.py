"""One BLAS thread for the simulator, without rescanning the loaded libraries every call.

``threadpool_limits`` finds the BLAS libraries anew on every call (measured 1.7 ms, about
3 % of a ``vtrack`` pass at 20 km/h). The simulator's BLAS are NumPy's and SciPy's (the
numba kernels call SciPy's through ``np.dot``); both are loaded before the controller is
built once per process.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from functools import lru_cache


@lru_cache(maxsize=1)
def _controller():
    import scipy.linalg.cython_blas  # noqa: F401  (load the BLAS the numba kernels call)
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def one_blas_thread() -> AbstractContextManager:
    """Context manager holding every BLAS library of the simulator to one thread."""
    return _controller().limit(limits=1, user_api="blas")
