"""The random speckle pattern: intensity, phase and column misalignment (Eqs. B.7-B.8).

A pattern column is one along-track speckle position s (an integer; the column
covers grid-cell columns s m ... (s + 1) m - 1). Across, column s holds
``speckles_across`` speckles; speckle k covers rows k n - o_s ... (k + 1) n - o_s - 1,
with o_s in 0 ... n - 1 drawn uniformly, so the speckle boundaries of
neighbouring columns do not line up (Section 2.1, Fig. 3b).

Determinism. Three independent streams, ``generator(seed, "speckle", task, q)``
with q = "intensity", "phase", "misalignment", are drawn column pair by column
pair in the order 0, -1, 1, -2, 2, ... (pair p holds columns p and -1 - p). A
pattern reaching further in either direction therefore extends a shorter one,
and position s is the same speckle whatever the speed, duration or filter
run-in: the same seed gives the same surface at every speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railldv.config import SpeckleParams
from railldv.errors import InvalidParameterError
from railldv.rng import generator
from railldv.speckle.geometry import SpeckleGeometry

TaskKey = str | int


@dataclass(frozen=True)
class SpecklePattern:
    """Speckle columns ``first_column ... first_column + len(offsets) - 1``.

    Attributes
    ----------
    first_column
        Along-track position s of row 0 of the arrays [speckles].
    intensity
        I_S per speckle, shape (columns, speckles_across) [same unit as mean_intensity].
    phase_rad
        theta_S per speckle in [-pi, pi), same shape [rad].
    offsets
        o_s, misalignment of each column across, in grid cells 0 ... n - 1 [-].
    grid_across
        n, grid cells per speckle across [-].
    """

    first_column: int
    intensity: np.ndarray
    phase_rad: np.ndarray
    offsets: np.ndarray
    grid_across: int

    @property
    def last_column(self) -> int:
        """Position of the last column held [speckles]."""
        return self.first_column + self.offsets.size - 1

    def rows_covered(self, detector_across_cells: int) -> np.ndarray:
        """Grid rows of the detector (0 ... d_n - 1) inside each speckle, shape like intensity.

        These are the a_k of Eq. 8 per unit of (along-overlap x cell area).
        """
        n = self.grid_across
        k = np.arange(self.intensity.shape[1])
        top = k[None, :] * n - self.offsets[:, None]
        lo = np.maximum(top, 0)
        hi = np.minimum(top + n, detector_across_cells)
        return np.maximum(hi - lo, 0)

    def column_sums(self, detector_across_cells: int, reference_phase_rad: float) -> np.ndarray:
        """Complex field summed over the detector rows, per grid-cell column of each speckle.

        C_s = sum_k rows_k sqrt(I_k) exp(i (theta_R - theta_k)) in units of one grid
        cell's area; constant over the m cell columns of speckle column s.
        """
        rows = self.rows_covered(detector_across_cells)
        field = np.sqrt(self.intensity) * np.exp(1j * (reference_phase_rad - self.phase_rad))
        return (rows * field).sum(axis=1)


def _pairs_needed(first_column: int, last_column: int) -> int:
    return max(last_column + 1, -first_column, 0)


def draw_pattern(
    params: SpeckleParams,
    geometry: SpeckleGeometry,
    first_column: int,
    last_column: int,
    *,
    seed: int = 0,
    task: TaskKey = 0,
) -> SpecklePattern:
    """Draw the speckle columns ``first_column ... last_column`` (inclusive) of a pattern.

    Intensity follows the negative exponential law with mean ``params.mean_intensity``
    (Eq. B.7), phase is uniform on [-pi, pi) (Eq. B.8), offsets uniform on 0 ... n - 1.
    """
    if last_column < first_column:
        raise InvalidParameterError(
            f"last_column ({last_column}) must be >= first_column ({first_column})"
        )
    pairs = _pairs_needed(first_column, last_column)
    across = geometry.speckles_across
    shape = (pairs, 2, across)
    intensity = generator(seed, "speckle", task, "intensity").exponential(
        params.mean_intensity, size=shape
    )
    phase = generator(seed, "speckle", task, "phase").uniform(-np.pi, np.pi, size=shape)
    offsets = generator(seed, "speckle", task, "misalignment").integers(
        0, geometry.grid_across, size=(pairs, 2)
    )
    positions = np.arange(first_column, last_column + 1)
    # column s >= 0 is pair s slot 0; column s < 0 is pair -1 - s slot 1
    pair = np.where(positions >= 0, positions, -1 - positions)
    slot = (positions < 0).astype(np.intp)
    return SpecklePattern(
        first_column=int(first_column),
        intensity=intensity[pair, slot],
        phase_rad=phase[pair, slot],
        offsets=offsets[pair, slot].astype(np.int64),
        grid_across=geometry.grid_across,
    )
