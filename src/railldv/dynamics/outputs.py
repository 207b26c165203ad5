"""The integrators' output arrays, carved from one buffer that a later pass may reuse.

A ``vtrack`` pass at 20 km/h writes about 36 MB of output. Fresh memory costs the kernel
its page faults and the operating system's zeroing on first touch (measured 5 ms of a
39 ms pass on one core, with NumPy's transparent-hugepage advice in effect). A study that
simulates pass after pass can hand a later pass the same, already mapped memory: the
module keeps the last :data:`KEPT_BUFFERS` buffers it gave out (two, so that a loop
that holds the previous run while it simulates the next reuses the one before) and gives
one out again only when nothing else refers to it any more (every output array is a view
holding a reference to its buffer, so a run, or any one of its arrays, still alive keeps
the buffer from reuse). At most :data:`MAX_KEPT_BYTES` are kept in all, so a long pass
does not pin its memory after the caller has let it go.
"""

from __future__ import annotations

import itertools
import math
import sys
import threading

import numpy as np

#: Output buffers kept for reuse after their passes, and their largest total size (bytes).
KEPT_BUFFERS = 2
MAX_KEPT_BYTES = 256 * 2**20
#: Each array's offset in the buffer is rounded up to this many float64 (64 bytes).
ALIGN_FLOATS = 8

_lock = threading.Lock()
_kept: list[np.ndarray] = []  # the last buffers given out, the newest last


def _reference_counts(buffers: list[np.ndarray]) -> list[int]:
    """``sys.getrefcount`` of each buffer, as seen from here (the list's, the loop's and
    the call's references; every view of a buffer adds one)."""
    return [sys.getrefcount(buf) for buf in buffers]


#: What :func:`_reference_counts` reports for a buffer that only its list refers to
#: (measured, not assumed: the count's meaning differs between Python versions).
_UNREFERENCED = _reference_counts([np.empty(0)])[0]


def _free_kept(n_floats: int) -> np.ndarray | None:
    """A kept buffer that nothing but this module refers to and that holds ``n_floats``."""
    for buf, count in zip(_kept, _reference_counts(_kept), strict=True):
        if count <= _UNREFERENCED and n_floats <= buf.size <= 2 * n_floats:
            return buf
    return None


def output_arrays(shapes: list[tuple[int, ...]]) -> list[np.ndarray]:
    """Uninitialised C-contiguous float64 arrays of these shapes, views of one buffer."""
    sizes = [math.prod(s) for s in shapes]
    offsets = [0, *itertools.accumulate(-(-n // ALIGN_FLOATS) * ALIGN_FLOATS for n in sizes)]
    n_floats = offsets[-1]
    with _lock:  # claim (hold a reference to) the buffer before another thread can look
        buf = _free_kept(n_floats)
        if buf is None:
            buf = np.empty(n_floats)
            _kept.append(buf)
            while len(_kept) > KEPT_BUFFERS or sum(b.nbytes for b in _kept) > MAX_KEPT_BYTES:
                _kept.pop(0)
        return [buf[o : o + n].reshape(s)
                for o, n, s in zip(offsets[:-1], sizes, shapes, strict=True)]
