"""Model validation and calibration against measurements (Fig. 5 of the paper).

- :func:`validate_recording`: per speed of a recording, the deviations between the
  simulator and the measurement (trackside sleeper vibration, separated speckle noise);
- :func:`calibrate`: bounded least squares of chosen track parameters so that the
  simulated sleeper responses match the trackside ones, with uncertainties and an
  identifiability check;
- :func:`simulated_lab_recording`: a V-Track-like recording made by the simulators
  (for tests and dry runs).

See ``docs/validation.md``.
"""

from __future__ import annotations

from railldv.synthetic.lab import SimulatedLabSpec, simulated_lab_recording
from railldv.validation.calibrate import CalibrationResult, calibrate
from railldv.validation.options import ValidationOptions
from railldv.validation.validate import ValidationResult, validate_recording

__all__ = [
    "CalibrationResult",
    "SimulatedLabSpec",
    "ValidationOptions",
    "ValidationResult",
    "calibrate",
    "simulated_lab_recording",
    "validate_recording",
]
