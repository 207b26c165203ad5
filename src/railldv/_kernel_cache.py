"""Numba's on-disk cache of railldv's kernels, keyed on all of railldv's kernel modules.

Numba keys a ``cache=True`` kernel's cache on its own source file: after a change to a
kernel it calls from another file, a warm cache still runs the old code (measured twice:
the one-call separation kernel ran a stale median of five in the sixth session and stale
spectral lines in the eighth, and a held-out benchmark run was lost to it). Here every
railldv kernel is keyed on the bytes of all of railldv's kernel modules as well (the
``.py`` files that use ``njit``), so a change to any kernel rebuilds every cache. Kernels
call kernels across subpackages (``oracles.dynamics_numba`` calls ``dynamics.kernels``),
so no narrower scope is safe; a change to a module without kernels (the CLI, the docs)
rebuilds nothing. Not covered: a compile-time constant a kernel takes from a module
without kernels.

This extends numba's own locators (``numba.core.caching``, whose list of locator classes
numba 0.68 reads when a kernel is decorated), only for files inside the railldv package:
:func:`install` runs in ``railldv/__init__.py``, before any kernel module is imported.
If numba's caching machinery differs from what this expects, :func:`install` returns
False and numba's own per-file keys apply; so does ``RAILLDV_KERNEL_CACHE_KEY=file`` in
the environment (``tools/mutation.py`` sets it: it writes each mutant into a source file
and drops the caches of that module's callers itself, where a change to any kernel module
would otherwise rebuild every cache for every mutant).
"""

from __future__ import annotations

import hashlib
import os
from functools import cache
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
#: numba.core.caching's locators extended here: the cache directory of NUMBA_CACHE_DIR,
#: then the module's own __pycache__ (numba's order).
_BASE_LOCATORS = ("UserProvidedCacheLocator", "InTreeCacheLocator")


def kernel_modules_stamp(root: Path) -> str:
    """A hash of the paths and bytes of every ``.py`` file under ``root`` that uses
    ``njit`` (sorted)."""
    digest = hashlib.blake2b(digest_size=16)
    for path in sorted(Path(root).rglob("*.py")):
        text = path.read_bytes()
        if b"njit" in text:
            digest.update(str(path.relative_to(root)).encode() + b"\0" + text + b"\0")
    return digest.hexdigest()


@cache
def _stamp_of(root: str) -> str:
    return kernel_modules_stamp(Path(root))


def _root_of(py_file: str, roots: tuple[Path, ...]) -> Path | None:
    path = Path(py_file).resolve()
    return next((root for root in roots if path.is_relative_to(root)), None)


def _stamped(base: type, roots: tuple[Path, ...]) -> type:
    """``base`` (a numba locator) whose source stamp also holds the stamp of the kernel
    modules under the kernel's root."""

    class KernelsStamped(base):
        railldv_roots = roots

        def get_source_stamp(self):
            root = _root_of(self._py_file, self.railldv_roots)
            return (super().get_source_stamp(), _stamp_of(str(root)))

        @classmethod
        def from_function(cls, py_func, py_file):
            if _root_of(py_file, cls.railldv_roots) is None:
                return None  # not railldv's: numba's own locators decide
            return super().from_function(py_func, py_file)

    KernelsStamped.__name__ = KernelsStamped.__qualname__ = (
        "KernelsStamped" + base.__name__.lstrip("_"))
    return KernelsStamped


def install(roots: tuple[Path, ...] = (PACKAGE_DIR,)) -> bool:
    """Key the numba caches of kernels under ``roots`` on the kernel modules under the same
    root as well (idempotent). False where numba's caching machinery is not the one this
    extends, or where ``RAILLDV_KERNEL_CACHE_KEY=file``."""
    if os.environ.get("RAILLDV_KERNEL_CACHE_KEY") == "file":
        return False
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover - numba is a dependency
        return False
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    classes = getattr(impl, "_locator_classes", None)
    bases = [getattr(caching, name, None) or getattr(caching, "_" + name, None)
             for name in _BASE_LOCATORS]
    if not isinstance(classes, list) or None in bases:
        return False
    roots = tuple(Path(r).resolve() for r in roots)
    if any(getattr(c, "railldv_roots", None) == roots for c in classes):
        return True
    classes[:0] = [_stamped(base, roots) for base in bases]
    return True
