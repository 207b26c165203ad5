"""Files on disk: the HDF5 access layer, the canonical format and the source readers.

- :mod:`railldv.io.hdf5`: the one HDF5 access layer (:class:`Hdf5File`, whole-array
  writes, lazy datasets, chunked reads, the atomic writer of the canonical format);
- :mod:`railldv.io.native`: the validated reader of the canonical format;
- :mod:`railldv.io.csv`, :mod:`railldv.io.tdms`, :mod:`railldv.io.matlab`: source
  formats, each a reader plugin behind :func:`import_recording` and a TOML mapping.
"""

from railldv.io.build import (
    convert_recording,
    import_recording,
    mapped_recording,
    rate_from_time,
)
from railldv.io.hdf5 import (
    Hdf5File,
    LazyDataset,
    read_attrs,
    read_ldv_chunk,
    read_signal_dataset,
    write_datasets,
    write_recording,
)
from railldv.io.mapping import ImportMapping, load_mapping, parse_mapping
from railldv.io.native import read_recording

__all__ = [
    "Hdf5File",
    "ImportMapping",
    "LazyDataset",
    "convert_recording",
    "import_recording",
    "load_mapping",
    "mapped_recording",
    "parse_mapping",
    "rate_from_time",
    "read_attrs",
    "read_ldv_chunk",
    "read_recording",
    "read_signal_dataset",
    "write_datasets",
    "write_recording",
]
