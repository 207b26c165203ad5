"""Speckle-translation noise of a train-borne LDV (Section 2.1, Appendix B; Rothberg 2006).

Public API:

- :func:`simulate_speckle`: noise xi(t) at the measurement rate [m/s].
- :func:`simulate_speckle_diagnostics`: every stage (theta_M, |I_M|, xi before and
  after the front end) in a :class:`SpeckleDiagnostics`.
- :func:`add_speckle_noise`: a sleeper's velocity fragment plus noise, as a
  :class:`SimulatedLdvSignal` keeping both parts.
- :func:`speckle_geometry`, :func:`draw_pattern`: the model's geometry and pattern.
"""

from __future__ import annotations

from railldv.speckle.geometry import SpeckleGeometry, speckle_geometry
from railldv.speckle.pattern import SpecklePattern, draw_pattern
from railldv.speckle.signal import SimulatedLdvSignal, add_speckle_noise
from railldv.speckle.simulate import (
    SpeckleDiagnostics,
    simulate_speckle,
    simulate_speckle_diagnostics,
)

__all__ = [
    "SimulatedLdvSignal",
    "SpeckleDiagnostics",
    "SpeckleGeometry",
    "SpecklePattern",
    "add_speckle_noise",
    "draw_pattern",
    "simulate_speckle",
    "simulate_speckle_diagnostics",
    "speckle_geometry",
]
