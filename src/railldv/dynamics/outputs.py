"""The integrators' output arrays, carved from one buffer that a later pass may reuse.

A ``vtrack`` pass at 20 km/h writes about 36 MB of output. Fresh memory costs the kernel
its page faults and the operating system's zeroing on first touch (measured 5 ms of a
39 ms pass on one core, with NumPy's transparent-hugepage advice in effect). A study that
simulates pass after pass and drops each run can hand the next pass the same, already
mapped memory: the module keeps the last buffer it gave out and gives it out again only
when nothing else refers to it any more (every output array is a view holding a
reference to it, so a run, or any one of its arrays, still alive keeps its buffer from
reuse). Buffers above :data:`MAX_KEPT_BYTES` are not kept, so a long pass does not pin
its memory after the caller has let it go.
"""

from __future__ import annotations

import sys
import threading

import numpy as np

#: The largest output buffer kept for reuse after its pass (bytes).
MAX_KEPT_BYTES = 256 * 2**20
#: Each array's offset in the buffer is rounded up to this many float64 (64 bytes).
ALIGN_FLOATS = 8

_lock = threading.Lock()
_kept: list[np.ndarray] = []  # at most one buffer, the last given out


def _free_kept(n_floats: int) -> np.ndarray | None:
    """The kept buffer if nothing but this module refers to it and it holds ``n_floats``."""
    if not _kept:
        return None
    buf = _kept[0]
    # references: _kept, ``buf`` and getrefcount's argument; any view adds one more
    if sys.getrefcount(buf) > 3 or not n_floats <= buf.size <= 2 * n_floats:
        return None
    return buf


def output_arrays(shapes: list[tuple[int, ...]]) -> list[np.ndarray]:
    """Uninitialised C-contiguous float64 arrays of these shapes, views of one buffer."""
    sizes = [int(np.prod(s)) for s in shapes]
    offsets = np.cumsum([0] + [-(-n // ALIGN_FLOATS) * ALIGN_FLOATS for n in sizes])
    n_floats = int(offsets[-1])
    with _lock:  # claim (hold a reference to) the buffer before another thread can look
        buf = _free_kept(n_floats)
        if buf is None:
            buf = np.empty(n_floats)
            _kept.clear()
            if buf.nbytes <= MAX_KEPT_BYTES:
                _kept.append(buf)
        return [buf[o : o + n].reshape(s)
                for o, n, s in zip(offsets[:-1], sizes, shapes, strict=True)]
