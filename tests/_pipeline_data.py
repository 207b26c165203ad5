"""Synthetic recordings for the pipeline tests, built once per session and written to disk."""

from __future__ import annotations

from pathlib import Path

from railldv.io import write_recording
from railldv.synthetic.simple import (
    SimpleFieldSpec,
    SimpleLabSpec,
    simple_field_recording,
    simple_lab_recording,
)

_BUILT: dict[object, tuple[Path, object]] = {}

#: The main field recording: 60 sleepers, 5-30 km/h, camera clock offset 0.35 s and drift
#: 150 ppm, 5 reference objects, body accelerometers.
FIELD = SimpleFieldSpec(n_sleepers=60, noise_bins=4, recording_id="field-60")
#: A short one for the tests that process several times.
SHORT = SimpleFieldSpec(n_sleepers=12, speed_min_kmh=12.0, speed_max_kmh=25.0, noise_bins=2,
                        noise_bank_pitches=4, n_references=3, recording_id="field-12", seed=3)
LAB = SimpleLabSpec()


def built(spec, folder: Path):
    """(path, Recording) of ``spec``, written to ``folder`` once per session."""
    if spec not in _BUILT:
        rec = (simple_lab_recording(spec) if isinstance(spec, SimpleLabSpec)
               else simple_field_recording(spec))
        path = write_recording(folder / f"{spec.recording_id}.h5", rec)
        _BUILT[spec] = (path, rec)
    return _BUILT[spec]
