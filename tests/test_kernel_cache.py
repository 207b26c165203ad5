"""Numba's on-disk cache keyed on all kernel modules (railldv._kernel_cache).

The hazard it removes, reproduced: a cached kernel ``f`` in ``a.py`` calls ``g`` in
``b.py``; after ``b.py`` changes, numba's own per-file key loads the old ``f`` (and the
old ``g`` inlined in it), so ``f()`` still returns the old value. Keyed on every kernel
module under the package, the cache of ``f`` is rebuilt.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from railldv import _kernel_cache

_RUN = textwrap.dedent("""
    import sys
    from pathlib import Path
    sys.path.insert(0, sys.argv[2])
    if sys.argv[1] == "stamped":
        from railldv import _kernel_cache
        assert _kernel_cache.install((Path(sys.argv[2]) / "pkg",))
    from pkg.a import f
    print(f())
""")


def _write_package(root: Path, value: int) -> None:
    pkg = root / "pkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from numba import njit\nfrom pkg.b import g\n\n\n"
                              "@njit(cache=True)\ndef f():\n    return g()\n")
    (pkg / "b.py").write_text(f"from numba import njit\n\n\n@njit(cache=True)\n"
                              f"def g():\n    return {value}\n")


def _call(root: Path, mode: str, cache_dir: Path) -> int:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    out = subprocess.run([sys.executable, "-c", _RUN, mode, str(root)], env=env,
                         capture_output=True, text=True, timeout=300, check=True)
    return int(out.stdout.strip())


@pytest.mark.parametrize(("mode", "after_the_change"), [("plain", 1), ("stamped", 2)])
def test_a_change_to_a_called_kernel_rebuilds_the_callers_cache(tmp_path, mode,
                                                                  after_the_change):
    _write_package(tmp_path, 1)
    cache_dir = tmp_path / f"cache-{mode}"
    assert _call(tmp_path, mode, cache_dir) == 1
    assert list(cache_dir.rglob("*.nbi"))  # a warm cache
    _write_package(tmp_path, 2)
    # numba's own key keeps the stale caller (the hazard); the stamped key rebuilds it
    assert _call(tmp_path, mode, cache_dir) == after_the_change


def test_the_stamp_follows_kernel_modules_only(tmp_path):
    (tmp_path / "sub").mkdir()
    kernel = tmp_path / "sub" / "k.py"
    kernel.write_text("from numba import njit\n")
    plain = tmp_path / "plain.py"
    plain.write_text("x = 1\n")
    first = _kernel_cache.kernel_modules_stamp(tmp_path)
    plain.write_text("x = 2\n")  # no kernel here: the same stamp
    assert _kernel_cache.kernel_modules_stamp(tmp_path) == first
    kernel.write_text("from numba import njit\n# changed\n")
    assert _kernel_cache.kernel_modules_stamp(tmp_path) != first


def test_it_stays_off_where_the_environment_asks(monkeypatch):
    monkeypatch.setenv("RAILLDV_KERNEL_CACHE_KEY", "file")
    assert _kernel_cache.install((Path("/nonexistent-root"),)) is False


def test_railldv_kernels_use_it():
    from railldv.separation import _fused

    assert _kernel_cache.install()  # already installed by import railldv: idempotent
    cache = _fused.separate_kernel._cache
    locator = cache._impl.locator
    assert type(locator).__name__.startswith("KernelsStamped")
    stamp = locator.get_source_stamp()
    assert stamp[1] == _kernel_cache.kernel_modules_stamp(_kernel_cache.PACKAGE_DIR)
