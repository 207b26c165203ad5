"""Is a dataset's declared extent backed by data in the file? (Checked without reading it.)

HDF5 reads a chunk that was never written, or a dataset whose data was never allocated,
as its fill value (zeros), so a truncated or half-written file would otherwise read back
as a complete recording of zeros. :func:`storage_problem` compares what a dataset
declares with what its file stores: every chunk present (compressed or not), contiguous
data of the full size, and all of it inside the file. It reads the chunk index only.
"""

from __future__ import annotations

import math
import os

import h5py

REIMPORT = "the file is truncated or was written incompletely: re-import it"


def storage_problem(ds: h5py.Dataset, file_size: int | None = None) -> str | None:
    """What is missing from ``ds``'s stored data (a message naming it), or None if complete.

    ``file_size`` is the size of the file in bytes (read from the file when None); a
    dataset whose data would end past it is reported as truncated.
    """
    if ds.size == 0:
        return None
    if file_size is None:
        file_size = os.stat(ds.file.filename).st_size
    plist = ds.id.get_create_plist()
    layout = plist.get_layout()
    if layout == h5py.h5d.VIRTUAL or plist.get_external_count() > 0:
        return (f"{ds.name}: its data lives in other files (virtual or external storage), "
                "which this reader does not follow; copy it into the file (h5repack) or "
                "re-import it")
    if layout == h5py.h5d.CHUNKED:
        return _chunk_problem(ds, file_size)
    if layout == h5py.h5d.CONTIGUOUS:
        return _contiguous_problem(ds, file_size)
    return None  # compact: the data is inside the object header, which was read


def _chunk_problem(ds: h5py.Dataset, file_size: int) -> str | None:
    expected = math.prod(math.ceil(n / c) for n, c in zip(ds.shape, ds.chunks, strict=True))
    stored = ds.id.get_num_chunks()
    if stored < expected:
        share = math.floor(100 * stored / expected)
        return (f"{ds.name}: declares shape {ds.shape} but stores only {stored} of "
                f"{expected} chunks ({share} %); {REIMPORT}")
    end = [0]

    def last_byte(info: h5py.h5d.StoreInfo) -> None:
        end[0] = max(end[0], info.byte_offset + info.size)

    ds.id.chunk_iter(last_byte)
    if end[0] > file_size:
        return (f"{ds.name}: its chunks end at byte {end[0]} but the file has only "
                f"{file_size} bytes; {REIMPORT}")
    return None


def _contiguous_problem(ds: h5py.Dataset, file_size: int) -> str | None:
    need = ds.size * ds.dtype.itemsize
    stored = ds.id.get_storage_size()
    offset = ds.id.get_offset()
    if offset is None or stored < need:
        share = math.floor(100 * stored / need)
        return (f"{ds.name}: declares shape {ds.shape} ({need} bytes) but its data is not "
                f"stored ({stored} bytes, {share} %); {REIMPORT}")
    if offset + stored > file_size:
        missing = offset + stored - file_size
        return (f"{ds.name}: its data ends at byte {offset + stored} but the file has only "
                f"{file_size} bytes ({missing} missing); {REIMPORT}")
    return None
