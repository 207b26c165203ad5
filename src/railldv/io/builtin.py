"""The built-in readers of ``railldv import``, registered when this module is imported.

Each opens its source module only when a file of its format is read, so pandas,
npTDMS and scipy.io load on demand. A reader of another format is added the same way,
in any package: see :mod:`railldv.io.registry`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import h5py

from railldv.io.registry import Reader

if TYPE_CHECKING:
    from railldv.io.base import Source
    from railldv.io.mapping import ImportMapping


class CsvReader(Reader):
    name = "csv"
    extensions = (".csv", ".txt")
    description = "text table, one channel per column named by its header (pandas)"

    @classmethod
    def open(cls, path: Path, mapping: ImportMapping | None = None) -> Source:
        from railldv.io.csv import CsvSource

        return CsvSource(path, None if mapping is None else mapping.csv)


class TdmsReader(Reader):
    name = "tdms"
    extensions = (".tdms",)
    description = "NI TDMS, channels 'group/channel', streamed (npTDMS)"

    @classmethod
    def open(cls, path: Path, mapping: ImportMapping | None = None) -> Source:
        from railldv.io.tdms import TdmsSource

        return TdmsSource(path)


class Mat72Reader(Reader):
    name = "mat"
    version = "7.2"
    extensions = (".mat",)
    description = "MATLAB up to v7.2, variables or 'struct.field' (scipy.io, in memory)"

    @classmethod
    def sniff(cls, path: Path) -> bool:
        return not h5py.is_hdf5(path)

    @classmethod
    def open(cls, path: Path, mapping: ImportMapping | None = None) -> Source:
        from railldv.io.matlab import Mat72Source

        return Mat72Source(path)


class Mat73Reader(Reader):
    name = "mat"
    version = "7.3"
    extensions = (".mat",)
    description = "MATLAB v7.3 (HDF5), variables or 'struct.field', read lazily (h5py)"

    @classmethod
    def sniff(cls, path: Path) -> bool:
        return h5py.is_hdf5(path)

    @classmethod
    def open(cls, path: Path, mapping: ImportMapping | None = None) -> Source:
        from railldv.io.matlab import Mat73Source

        return Mat73Source(path)


class Hdf5Reader(Reader):
    name = "hdf5"
    extensions = (".h5", ".hdf5")
    description = "HDF5, datasets by path, e.g. a canonical railldv recording (h5py)"

    @classmethod
    def sniff(cls, path: Path) -> bool:
        return h5py.is_hdf5(path)

    @classmethod
    def open(cls, path: Path, mapping: ImportMapping | None = None) -> Source:
        from railldv.io.hdf5_source import Hdf5Source

        return Hdf5Source(path)


class UffReader(Reader):
    name = "uff"
    extensions = (".uff", ".unv")
    description = "UFF58 time records, by description, 'node:dir' or '#k' (pyuff, in memory)"

    @classmethod
    def open(cls, path: Path, mapping: ImportMapping | None = None) -> Source:
        from railldv.io.uff import UffSource

        return UffSource(path)
