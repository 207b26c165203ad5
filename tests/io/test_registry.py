"""The reader registry: built-ins, lookup by name and extension, runtime and entry-point plugins."""

from __future__ import annotations

import importlib.metadata
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pandas as pd
import pytest
import scipy.io

from railldv.errors import ConfigError, RecordingError
from railldv.io import (
    ENTRY_POINT_GROUP,
    Reader,
    Source,
    format_of,
    formats,
    import_recording,
    parse_mapping,
    reader_for,
    write_recording,
)
from railldv.io import registry as reg
from railldv.io.builtin import CsvReader, Hdf5Reader, Mat72Reader, Mat73Reader, TdmsReader

MINIMAL = {
    "ldv": {"velocity": "v", "fs_hz": 1000, "reference_times": "lref"},
    "camera": {"sleeper_times": "cam", "reference_times": "cref"},
    "track": {"sleeper_spacing_m": 0.6, "sleeper_width_m": 0.22},
}
ARRAYS = {"v": np.linspace(-1e-3, 1e-3, 100), "cam": np.array([0.01, 0.05, 0.09]),
          "cref": np.array([0.01, 0.09]), "lref": np.array([0.02, 0.08])}


@pytest.fixture
def registry(monkeypatch):
    """A private copy of the registry (built-ins loaded) and fresh plugin state."""
    reg.readers()
    monkeypatch.setattr(reg, "_READERS", dict(reg._READERS))
    monkeypatch.setattr(reg, "_PLUGINS", reg._Plugins())
    monkeypatch.setattr(importlib.metadata, "entry_points", lambda group: [])
    return reg


def _npz_reader():
    """A complete reader of NumPy .npz archives, defined (so registered) when called."""

    class NpzSource(Source):
        format = "npz"

        def __init__(self, path):
            super().__init__(path)
            with np.load(path) as archive:
                self.arrays = dict(archive)

        def names(self):
            return list(self.arrays)

        def channel(self, name, field="channel"):
            if name not in self.arrays:
                raise self.missing(name, field)
            return self.arrays[name]

    class NpzReader(Reader):
        name = "npz"
        extensions = (".npz",)

        @classmethod
        def open(cls, path, mapping=None):
            return NpzSource(path)

    return NpzReader


def test_the_registry_holds_exactly_the_builtin_readers():
    # A fresh interpreter: nothing another test registered, no entry points installed.
    code = ("from railldv.io import formats, readers\n"
            "print(formats(), [(r.label(), r.extensions) for r in readers()])")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.strip() == (
        "['csv', 'hdf5', 'mat', 'tdms', 'uff'] [('csv', ('.csv', '.txt')), ('tdms', "
        "('.tdms',)), ('mat 7.2', ('.mat',)), ('mat 7.3', ('.mat',)), ('hdf5', ('.h5', "
        "'.hdf5')), ('uff', ('.uff', '.unv'))]"
    )


def test_the_lookup_functions_are_not_shadowed_by_modules():
    import railldv.io
    import railldv.io.builtin

    for name in ("readers", "formats", "reader_for", "format_of"):
        assert getattr(railldv.io, name) is getattr(reg, name), name


def test_extension_picks_the_reader_and_sniffing_the_matlab_version(tmp_path, registry):
    files = {"a.csv": CsvReader, "b.TXT": CsvReader, "c.tdms": TdmsReader,
             "d.h5": Hdf5Reader, "e.HDF5": Hdf5Reader}
    for name, reader in files.items():
        (tmp_path / name).write_bytes(b"x")
        assert reader_for(tmp_path / name) is reader, name
    old = tmp_path / "old.mat"
    scipy.io.savemat(old, {"x": np.arange(3.0)})
    new = tmp_path / "new.mat"
    with h5py.File(new, "w") as f:
        f["x"] = np.arange(3.0)[None, :]
    assert reader_for(old) is Mat72Reader and reader_for(new) is Mat73Reader
    # format wins over the extension; both MATLAB readers are "mat", so no file is needed
    assert reader_for(new, "mat") is Mat73Reader and reader_for(old, "hdf5") is Hdf5Reader
    assert format_of(tmp_path / "absent.mat") == "mat"
    with pytest.raises(RecordingError, match=r"x\.wav: unknown source format '\.wav'; use "
                       r"one of \.csv, \.h5, \.hdf5, \.mat, \.tdms, \.txt, \.uff, \.unv "
                       r"or set format"):
        format_of(tmp_path / "x.wav")
    with pytest.raises(RecordingError, match=r"absent\.csv: no such source file"):
        reader_for(tmp_path / "absent.csv")


def test_a_reader_defined_at_runtime_is_used_by_import_recording(tmp_path, registry):
    npz = _npz_reader()
    assert "npz" in formats() and npz in reg.readers()
    np.savez(tmp_path / "run.npz", **ARRAYS)
    rec = import_recording(tmp_path / "run.npz", parse_mapping(MINIMAL))
    np.testing.assert_array_equal(rec.ldv_velocity.data, ARRAYS["v"])
    np.testing.assert_array_equal(rec.camera_sleeper_times_s, ARRAYS["cam"])
    assert rec.metadata["source_format"] == "npz"
    # by name, whatever the extension
    (tmp_path / "run.npz").rename(tmp_path / "run.bin")
    rec = import_recording(tmp_path / "run.bin", parse_mapping({**MINIMAL, "format": "npz"}))
    assert rec.history[0]["params"]["format"] == "npz"


def test_unknown_format_names_the_registered_ones(tmp_path, registry):
    with pytest.raises(ConfigError, match=r"format: unknown source format 'wav'; registered "
                       r"formats: csv, hdf5, mat, tdms, uff \(others come as railldv\.readers"):
        parse_mapping({**MINIMAL, "format": "wav"})
    (tmp_path / "a.csv").write_text("v\n1\n")
    with pytest.raises(ConfigError, match="unknown source format 'wav'; registered formats: "
                       "csv, hdf5, mat, tdms"):
        reader_for(tmp_path / "a.csv", "wav")
    assert parse_mapping({**MINIMAL, "format": "tdms"}).format == "tdms"


def test_bad_reader_classes_are_refused(registry):
    with pytest.raises(ConfigError, match=r"name 'Wav' must be lower-case"):
        type("Bad", (Reader,), {"name": "Wav", "open": classmethod(lambda c, p, m=None: p)})
    with pytest.raises(ConfigError, match=r"extensions must be a tuple like \('\.csv',\)"):
        type("Bad", (Reader,), {"name": "wav", "extensions": ".wav",
                                "open": classmethod(lambda c, p, m=None: p)})
    with pytest.raises(ConfigError, match=r"implement the classmethod open"):
        type("Bad", (Reader,), {"name": "wav"})
    with pytest.raises(ConfigError, match=r"format 'csv' is already read by "
                       r"railldv\.io\.builtin\.CsvReader; choose another name"):
        type("MyCsv", (Reader,), {"name": "csv", "open": classmethod(lambda c, p, m=None: p)})
    assert reg.readers()[0] is CsvReader


def test_readers_that_all_decline_a_file_say_so(tmp_path, registry):
    for version in ("1", "2"):
        type(f"Raw{version}", (Reader,), {
            "name": "raw", "version": version, "extensions": (".raw",),
            "sniff": classmethod(lambda c, p: False),
            "open": classmethod(lambda c, p, m=None: p)})
    (tmp_path / "x.raw").write_bytes(b"\0")
    with pytest.raises(RecordingError, match=r"x\.raw: not a raw 1 or raw 2 file"):
        reader_for(tmp_path / "x.raw")


def _velocity_from(channel):
    return parse_mapping({**MINIMAL, "ldv": {**MINIMAL["ldv"], "velocity": channel}})


def test_the_hdf5_reader_reimports_a_canonical_recording(tmp_path, recording):
    path = write_recording(tmp_path / "canonical.h5", recording)
    mapping = parse_mapping({
        "recording_id": "again",
        "ldv": {"velocity": "ldv/velocity", "reference_times": "ldv/reference_times_s",
                "units": "mm/s", "scale": 1e3},
        "camera": {"sleeper_times": "camera/sleeper_times_s",
                   "reference_times": "camera/reference_times_s"},
        "track": {"sleeper_spacing_m": 0.6, "sleeper_width_m": 0.22},
        "trackside": {"channels": ["trackside/acceleration"], "sleeper_indices": [4, 5, 6]},
    })
    rec = import_recording(path, mapping)
    np.testing.assert_allclose(rec.ldv_velocity.data, recording.ldv_velocity.data, rtol=1e-15)
    side = rec.trackside.acceleration
    np.testing.assert_array_equal(side.data, recording.trackside.acceleration.data)
    assert (side.fs_hz, side.t0_s) == (recording.ldv_velocity.fs_hz / 2, 0.25)  # attributes
    np.testing.assert_array_equal(rec.ldv_reference_times_s, recording.ldv_reference_times_s)
    assert rec.metadata["source_format"] == "hdf5"
    with pytest.raises(RecordingError, match=r"canonical\.h5: ldv\.velocity: channel 'nope' "
                       r"not found; the file has: .*'ldv/velocity'"):
        import_recording(path, _velocity_from("nope"))
    with h5py.File(path, "a") as f:
        f["notes"] = np.array([b"a", b"b"])
    with pytest.raises(RecordingError, match=r"ldv\.velocity: dataset 'notes' \(shape \(2,\), "
                       r"dtype \|S1\) is not a numeric vector or matrix"):
        import_recording(path, _velocity_from("notes"))


# ----------------------------------------------------------------------- entry points
PLUGIN = '''
import numpy as np
from railldv.io import Reader, Source


class ColumnsSource(Source):
    def __init__(self, path):
        super().__init__(path)
        self.columns = {}
        for line in path.read_text().splitlines():
            name, _, values = line.partition(":")
            self.columns[name.strip()] = np.array(values.split(), float)

    def names(self):
        return list(self.columns)

    def channel(self, name, field="channel"):
        if name not in self.columns:
            raise self.missing(name, field)
        return self.columns[name]


class ColumnsReader(Reader):
    name = "columns"
    extensions = (".cols",)

    @classmethod
    def open(cls, path, mapping=None):
        return ColumnsSource(path)
'''


@pytest.fixture
def plugin_module(tmp_path, monkeypatch):
    (tmp_path / "railldv_columns_plugin.py").write_text(textwrap.dedent(PLUGIN))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "railldv_columns_plugin"
    sys.modules.pop("railldv_columns_plugin", None)


def _entry_points(monkeypatch, *values):
    calls = []
    found = [importlib.metadata.EntryPoint(name=f"p{i}", value=v, group=ENTRY_POINT_GROUP)
             for i, v in enumerate(values)]

    def entry_points(group):
        calls.append(group)
        return found

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    return calls


def test_an_entry_point_reader_is_found_once_and_used(tmp_path, registry, monkeypatch,
                                                      plugin_module):
    calls = _entry_points(monkeypatch, f"{plugin_module}:ColumnsReader")
    assert plugin_module not in sys.modules  # nothing is imported before a lookup
    assert formats() == ["columns", "csv", "hdf5", "mat", "tdms", "uff"]
    assert formats() and calls == [ENTRY_POINT_GROUP]  # loaded once
    src = tmp_path / "run.cols"
    src.write_text("\n".join(f"{k}: {' '.join(map(str, v))}" for k, v in ARRAYS.items()))
    rec = import_recording(src, parse_mapping({**MINIMAL, "format": "columns"}))
    np.testing.assert_allclose(rec.ldv_velocity.data, ARRAYS["v"])
    assert rec.metadata["source_format"] == "columns"


def test_an_entry_point_naming_a_module_registers_its_readers(registry, monkeypatch,
                                                              plugin_module):
    _entry_points(monkeypatch, plugin_module)
    assert "columns" in formats()


@pytest.mark.parametrize(("value", "match"), [
    ("railldv_no_such_plugin:Reader", r"reader plugin 'p0' \(railldv\.readers: "
     r"railldv_no_such_plugin:Reader\) failed to import: ModuleNotFoundError: .*; fix or "
     "uninstall that package"),
    ("numpy:pi", r"names 3\.14.*, neither a railldv\.io\.Reader subclass"),
    ("json", r"names <module 'json'.*neither a railldv\.io\.Reader subclass with a name nor "
     "a module defining one"),
])
def test_a_broken_entry_point_is_a_clear_error_every_time(tmp_path, registry, monkeypatch,
                                                          value, match):
    calls = _entry_points(monkeypatch, value)
    for _ in range(2):
        with pytest.raises(ConfigError, match=match):
            formats()
    assert len(calls) == 1  # not imported again
    (tmp_path / "a.csv").write_text("v\n1\n")
    with pytest.raises(ConfigError, match=r"invalid import mapping: format: reader plugin 'p0'"):
        parse_mapping({**MINIMAL, "format": "csv"})


def test_builtin_readers_import_their_libraries_only_when_used():
    code = ("import sys\nimport railldv.io\nfrom railldv.io import formats\nformats()\n"
            "print(sorted(m for m in ('pandas', 'nptdms', 'scipy.io') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.strip() == "[]"


def test_csv_reader_still_honours_the_mapping_csv_options(tmp_path):
    src = tmp_path / "semi.txt"
    pd.DataFrame({k: pd.Series(v) for k, v in ARRAYS.items()}).to_csv(src, sep=";",
                                                                      index=False)
    rec = import_recording(src, parse_mapping({**MINIMAL, "csv": {"delimiter": ";"}}))
    np.testing.assert_allclose(rec.ldv_velocity.data, ARRAYS["v"])
