"""railldv: train-borne laser Doppler vibrometer measurement of railway track.

Simulate the train-track-LDV system and speckle noise, separate sleeper
vibration from speckle noise, study speed dependence, and process recordings,
after Zeng, Núñez & Li (2024), doi:10.1111/mice.13150.

The public API is imported lazily so that ``import railldv`` stays fast and
the numba kernels compile only when used.
"""

from __future__ import annotations

import importlib
from typing import Any

from railldv import _compat, _kernel_cache

_kernel_cache.install()  # before any kernel module is imported (railldv._kernel_cache)

from railldv.config import (  # noqa: E402
    RailLdvConfig,
    SeparationParams,
    load_config,
    preset_names,
)
from railldv.provenance import package_version  # noqa: E402

__version__ = package_version()
_compat.install()

# public name -> module that defines it
_LAZY: dict[str, str] = {
    # simulation
    "simulate_track": "railldv.dynamics",
    "TrackRun": "railldv.dynamics",
    "read_track_run": "railldv.synthetic.trackrun",
    "write_track_run": "railldv.synthetic.trackrun",
    "track_receptance": "railldv.dynamics",
    "TrackReceptance": "railldv.dynamics",
    "simulate_ldv_signal": "railldv.ldv",
    "sleeper_ldv_signal": "railldv.ldv",
    "simulate_speckle": "railldv.speckle",
    "simulate_speckle_diagnostics": "railldv.speckle",
    "SpeckleDiagnostics": "railldv.speckle",
    "add_speckle_noise": "railldv.speckle",
    "SimulatedLdvSignal": "railldv.speckle",
    # separation
    "separate": "railldv.separation",
    "separate_batch": "railldv.separation",
    "Separation": "railldv.separation",
    # recordings
    "Recording": "railldv.recording",
    "read_recording": "railldv.io",
    "write_recording": "railldv.io",
    "import_recording": "railldv.io",
    "synchronise": "railldv.processing",
    "RecordingResult": "railldv.processing",
    "ProcessOptions": "railldv.processing.options",
    "process_recording": "railldv.workflows",
    "process_recordings": "railldv.workflows",
    "query": "railldv.results",
    # studies, validation
    "StudySettings": "railldv.studies",
    "StudyResult": "railldv.studies",
    "compute_study": "railldv.studies",
    "run_study": "railldv.workflows",
    "validate_recording": "railldv.validation",
    "calibrate": "railldv.validation",
    "simulated_lab_recording": "railldv.synthetic.lab",
    # where work runs
    "Execution": "railldv.parallel",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'railldv' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])


__all__ = [
    "RailLdvConfig",
    "SeparationParams",
    "__version__",
    "load_config",
    "preset_names",
    *_LAZY,
]
