"""Old module paths of railldv 0.1, kept for one release with a DeprecationWarning.

railldv 0.2 moved its modules into layers (see docs/architecture.md). Importing an old
path (``railldv.recordings.pipeline``, ``railldv.store``, ...) warns and returns the
module at its new home, the same module object, so ``isinstance`` and monkeypatching
keep working. ``railldv.recordings`` itself forwards the names it used to export.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
import warnings
from typing import Any

#: old module path -> new module path
MOVED: dict[str, str] = {
    "railldv.dynamics.baseline": "railldv.oracles.dynamics",
    "railldv.dynamics.plot": "railldv.viz.dynamics",
    "railldv.plots": "railldv.viz.study",
    "railldv.recordings.batch": "railldv.runs.batch",
    "railldv.recordings.blocks": "railldv.processing.blocks",
    "railldv.recordings.checkpoint": "railldv.runs.checkpoint",
    "railldv.recordings.figures": "railldv.viz.recording",
    "railldv.recordings.hdf5": "railldv.io.hdf5",
    "railldv.recordings.integrate": "railldv.processing.integrate",
    "railldv.recordings.io": "railldv.io",
    "railldv.recordings.io.base": "railldv.io.base",
    "railldv.recordings.io.build": "railldv.io.build",
    "railldv.recordings.io.csv": "railldv.io.csv",
    "railldv.recordings.io.mapping": "railldv.io.mapping",
    "railldv.recordings.io.matlab": "railldv.io.matlab",
    "railldv.recordings.io.tdms": "railldv.io.tdms",
    "railldv.recordings.lab": "railldv.processing.lab",
    "railldv.recordings.long_synthetic": "railldv.synthetic.long",
    "railldv.recordings.options": "railldv.processing.options",
    "railldv.recordings.outputs": "railldv.runs.outputs",
    "railldv.recordings.pipeline": "railldv.processing.pipeline",
    "railldv.recordings.quality": "railldv.processing.quality",
    "railldv.recordings.reader": "railldv.io.native",
    "railldv.recordings.reference": "railldv.oracles.processing",
    "railldv.recordings.schema": "railldv.recording",
    "railldv.recordings.segmentation": "railldv.processing.segmentation",
    "railldv.recordings.simple_synthetic": "railldv.synthetic.simple",
    "railldv.recordings.spectrum": "railldv.processing.spectrum",
    "railldv.recordings.speed": "railldv.processing.speed",
    "railldv.recordings.sync": "railldv.processing.sync",
    "railldv.recordings.synthetic": "railldv.synthetic.field",
    "railldv.recordings.synthetic_parts": "railldv.synthetic.parts",
    "railldv.separation.plot": "railldv.viz.separation",
    "railldv.signals": "railldv.ldv",
    "railldv.speckle.plot": "railldv.viz.speckle",
    "railldv.speckle.reference": "railldv.oracles.speckle",
    "railldv.store": "railldv.results.store",
    "railldv.studies.report": "railldv.report.study",
    "railldv.validation.outputs": "railldv.report.validation",
    "railldv.validation.synthetic_lab": "railldv.synthetic.lab",
}

#: names ``railldv.recordings`` exported -> the module that now defines them
RECORDINGS_NAMES: dict[str, str] = {
    **dict.fromkeys(["LazyDataset", "read_ldv_chunk", "write_recording", "read_recording"],
                    "railldv.io"),
    **dict.fromkeys(["FORMAT_NAME", "FORMAT_VERSION", "Channel", "Encoder", "EncoderGeometry",
                     "Recording", "TrackGeometry", "Trackside", "recording_problems"],
                    "railldv.recording"),
    **dict.fromkeys(["SegmentPlan", "SleeperMetrics", "combine_segment_results",
                     "combine_weighted", "gaussian_weights", "iter_sleeper_segments",
                     "plan_centre_segments", "plan_segments", "segment_offsets_m", "snr_db",
                     "interval_outliers", "sleeper_speeds_kmh", "sleeper_speeds_m_s",
                     "ClockSync", "SyncWarning", "synchronise", "sleeper_times_from_encoder",
                     "spot_position_m"], "railldv.processing"),
}


def _warn(old: str, new: str) -> None:
    warnings.warn(f"{old} moved to {new} in railldv 0.2; the old path goes in 0.3",
                  DeprecationWarning, stacklevel=3)


class _Alias(importlib.abc.Loader):
    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        _warn(spec.name, self.new)
        return importlib.import_module(self.new)

    def exec_module(self, module: types.ModuleType) -> None:
        """The module is the new one, already executed."""


class _Recordings(importlib.abc.Loader):
    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        module = types.ModuleType(spec.name, "Deprecated: see railldv.io, railldv.processing.")
        module.__path__ = []  # a package, so that old submodule paths resolve through MOVED

        def __getattr__(name: str) -> Any:
            home = RECORDINGS_NAMES.get(name)
            if home is None:
                raise AttributeError(f"module 'railldv.recordings' has no attribute {name!r}")
            _warn(f"railldv.recordings.{name}", f"{home}.{name}")
            return getattr(importlib.import_module(home), name)

        module.__getattr__ = __getattr__  # type: ignore[method-assign]
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        """Nothing to run: names resolve on access."""


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname: str, path: Any = None,
                  target: Any = None) -> importlib.machinery.ModuleSpec | None:
        if fullname == "railldv.recordings":
            return importlib.machinery.ModuleSpec(fullname, _Recordings(), is_package=True)
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Alias(new))


def install() -> None:
    """Put the old paths on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())
