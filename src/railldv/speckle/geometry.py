"""Geometry and time base of the speckle-translation model (Section 2.1, Appendix B).

The speckle pattern on the photodetector is a grid of square speckles of side
l_C (Eq. B.6), each split into m x n grid cells (m along the translation, n
across; Rothberg 2006). The pattern moves over the photodetector by one speckle
per correlation time tau_C (Eq. B.9), i.e. at l_C / tau_C, so one grid cell
(one partial transition) takes tau_C / m: that is the internal time step.

Equivalently (and how the code is written) the photodetector moves over a fixed
pattern: at step j it covers the grid-cell columns j ... j + A m - 1 along and
the rows 0 ... A n - 1 across. Step 0 is time 0; steps may be negative (the
filter run-in before t = 0 sees pattern columns at negative positions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from railldv.config import SpeckleParams
from railldv.errors import InvalidParameterError
from railldv.units import check_speed_kmh, kmh_to_ms


@dataclass(frozen=True)
class SpeckleGeometry:
    """Resolved speckle geometry and internal time base at one speed.

    Attributes
    ----------
    speckle_size_m
        l_C, speckle side on the photodetector (Eq. B.6) [m].
    correlation_time_s
        tau_C, time for the pattern to advance by one speckle (Eq. B.9) [s].
    grid_along, grid_across
        m and n, grid cells per speckle along / across the translation [-].
    detector_along_cells, detector_across_cells
        round(A m) and round(A n): the photodetector of A l_C x A l_C in grid cells [-].
    speckles_across
        Speckles stored per pattern column: enough to cover the detector rows for
        any misalignment 0 ... n - 1 [-].
    speed_kmh
        Vehicle speed v [km/h].
    """

    speckle_size_m: float
    correlation_time_s: float
    grid_along: int
    grid_across: int
    detector_along_cells: int
    detector_across_cells: int
    speckles_across: int
    speed_kmh: float

    @property
    def step_s(self) -> float:
        """Internal time step tau_C / m: one partial transition (Eq. 10) [s]."""
        return self.correlation_time_s / self.grid_along

    @property
    def internal_rate_hz(self) -> float:
        """Internal sampling rate m / tau_C [Hz]."""
        return self.grid_along / self.correlation_time_s

    @property
    def detector_speed_m_s(self) -> float:
        """Speed of the pattern relative to the photodetector, l_C / tau_C [m/s]."""
        return self.speckle_size_m / self.correlation_time_s

    @property
    def cell_area_m2(self) -> float:
        """Area of one grid cell, (l_C / m)(l_C / n) [m^2]."""
        return self.speckle_size_m**2 / (self.grid_along * self.grid_across)

    def steps_for(self, duration_s: float) -> float:
        """Number of partial transitions in ``duration_s`` (not rounded) [-]."""
        return duration_s / self.step_s


def speckle_geometry(params: SpeckleParams, speed_kmh: float) -> SpeckleGeometry:
    """Resolve l_C, tau_C and the detector size in grid cells at ``speed_kmh``.

    Raises
    ------
    InvalidParameterError
        Speed not finite and > 0, grid sizes below 1, or a detector smaller than
        one grid cell (A m or A n rounds to 0).
    """
    speed = check_speed_kmh(speed_kmh)
    m, n = int(params.grid_along), int(params.grid_across)
    if m < 1 or n < 1:
        raise InvalidParameterError(
            f"speckle.grid_along and speckle.grid_across must be >= 1, got m={m}, n={n}"
        )
    area = float(params.detector_speckles)
    if not (math.isfinite(area) and area > 0):
        raise InvalidParameterError(f"speckle.detector_speckles must be > 0, got {area!r}")
    d_m, d_n = round(area * m), round(area * n)
    if d_m < 1 or d_n < 1:
        raise InvalidParameterError(
            f"the photodetector (A={area} speckles) is smaller than one grid cell "
            f"(A*m={area * m:g}, A*n={area * n:g}); raise speckle.detector_speckles or the grids"
        )
    # Rows 0 ... d_n - 1 with a column shifted by o in 0 ... n - 1 cells touch speckles
    # floor(o / n) ... floor((d_n - 1 + o) / n).
    across = (d_n + n - 2) // n + 1
    return SpeckleGeometry(
        speckle_size_m=params.speckle_size_m,
        correlation_time_s=params.correlation_time_s(kmh_to_ms(speed)),
        grid_along=m,
        grid_across=n,
        detector_along_cells=d_m,
        detector_across_cells=d_n,
        speckles_across=across,
        speed_kmh=speed,
    )
