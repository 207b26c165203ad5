"""Files on disk: the HDF5 access layer, the canonical format and the source readers.

- :mod:`railldv.io.hdf5`: the one HDF5 access layer (:class:`Hdf5File`, whole-array
  writes, lazy datasets, chunked reads, the atomic writer of the canonical format);
- :mod:`railldv.io.native`: the validated reader of the canonical format;
- :mod:`railldv.io.storage`: is every dataset's declared extent stored (every chunk,
  compressed or not, inside the file)? Checked by every reader, without reading data;
- :mod:`railldv.io.destination`: where a file is written, checked first, and every OS
  failure of the write one :class:`~railldv.errors.StoreError` saying what to change;
- :mod:`railldv.io.registry`: the reader registry behind :func:`import_recording` and a
  TOML mapping; the built-in readers (:mod:`railldv.io.builtin`: CSV, NI TDMS, MATLAB
  v7.2 and v7.3, HDF5) and plugins of the entry-point group ``railldv.readers``.
"""

from railldv.io.base import Source
from railldv.io.build import (
    convert_recording,
    import_recording,
    mapped_recording,
    rate_from_time,
)
from railldv.io.hdf5 import (
    Hdf5File,
    LazyDataset,
    held_open,
    read_attrs,
    read_ldv_chunk,
    read_signal_dataset,
    write_datasets,
    write_recording,
)
from railldv.io.mapping import ImportMapping, load_mapping, parse_mapping
from railldv.io.native import read_recording
from railldv.io.registry import (
    ENTRY_POINT_GROUP,
    Reader,
    format_of,
    formats,
    reader_for,
    readers,
    register_reader,
    unregister_reader,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "Hdf5File",
    "ImportMapping",
    "LazyDataset",
    "Reader",
    "Source",
    "convert_recording",
    "format_of",
    "formats",
    "held_open",
    "import_recording",
    "load_mapping",
    "mapped_recording",
    "parse_mapping",
    "rate_from_time",
    "read_attrs",
    "read_ldv_chunk",
    "read_recording",
    "read_signal_dataset",
    "reader_for",
    "readers",
    "register_reader",
    "unregister_reader",
    "write_datasets",
    "write_recording",
]
