"""The simulator's one-BLAS-thread context covers every BLAS it calls."""

from __future__ import annotations

from threadpoolctl import threadpool_info, threadpool_limits

from railldv.dynamics.blas import one_blas_thread


def test_one_blas_thread_limits_numpy_and_scipy_blas_and_restores_them():
    import scipy.linalg.cython_blas  # noqa: F401  (the BLAS the numba kernels call)

    with threadpool_limits(limits=2, user_api="blas"):
        before = {i["filepath"]: i["num_threads"] for i in threadpool_info()
                  if i["user_api"] == "blas"}
        assert len(before) >= 1
        with one_blas_thread():
            inside = {i["filepath"]: i["num_threads"] for i in threadpool_info()
                      if i["user_api"] == "blas"}
        after = {i["filepath"]: i["num_threads"] for i in threadpool_info()
                 if i["user_api"] == "blas"}
    assert set(inside) == set(before)
    assert all(n == 1 for n in inside.values()), inside
    assert after == before
