"""Straightforward reference of Eqs. 8 and B.5: at every step, every speckle's overlap.

Written for clarity, not speed: for each detector position it computes the
overlap area a_k of the photodetector with every speckle of the pattern from the
rectangles' coordinates in metres, then Eq. 8 as the arctan of the two sums and
Eq. B.5 as the double sum over speckle pairs. The tests compare the fast moving
box sum with it; ``railldv bench speckle`` times it as the baseline.
"""

from __future__ import annotations

import numpy as np

from railldv.speckle.geometry import SpeckleGeometry
from railldv.speckle.pattern import SpecklePattern


def _speckle_rectangles(pattern: SpecklePattern, geometry: SpeckleGeometry):
    """Along / across extents [m] of every speckle, flattened (columns x speckles_across)."""
    size = geometry.speckle_size_m
    cell_across = size / geometry.grid_across
    columns = pattern.first_column + np.arange(pattern.offsets.size)
    k = np.arange(pattern.intensity.shape[1])
    x0 = np.repeat(columns * size, k.size)
    y0 = ((k[None, :] * geometry.grid_across - pattern.offsets[:, None]) * cell_across).ravel()
    return x0, x0 + size, y0, y0 + size


def overlap_areas(
    pattern: SpecklePattern, geometry: SpeckleGeometry, step: int
) -> np.ndarray:
    """a_k: area of every speckle on the photodetector at ``step`` [m^2], flattened."""
    x0, x1, y0, y1 = _speckle_rectangles(pattern, geometry)
    cell_along = geometry.speckle_size_m / geometry.grid_along
    cell_across = geometry.speckle_size_m / geometry.grid_across
    det_x0 = step * cell_along
    det_x1 = (step + geometry.detector_along_cells) * cell_along
    det_y1 = geometry.detector_across_cells * cell_across
    along = np.clip(np.minimum(x1, det_x1) - np.maximum(x0, det_x0), 0.0, None)
    across = np.clip(np.minimum(y1, det_y1) - np.maximum(y0, 0.0), 0.0, None)
    return along * across


def brute_force_theta(
    pattern: SpecklePattern,
    geometry: SpeckleGeometry,
    steps: np.ndarray,
    reference_phase_rad: float = 0.0,
) -> np.ndarray:
    """theta_M (Eq. 8) at each of ``steps``, as the arctan in (-pi/2, pi/2) [rad]."""
    amplitude = np.sqrt(pattern.intensity).ravel()
    phase = (reference_phase_rad - pattern.phase_rad).ravel()
    out = np.empty(len(steps))
    for i, step in enumerate(steps):
        a = overlap_areas(pattern, geometry, int(step))
        numerator = np.sum(a * amplitude * np.sin(phase))
        denominator = np.sum(a * amplitude * np.cos(phase))
        out[i] = np.arctan(numerator / denominator)
    return out


def brute_force_intensity(
    pattern: SpecklePattern, geometry: SpeckleGeometry, steps: np.ndarray
) -> np.ndarray:
    """I_M (Eq. B.5): sqrt of the double sum over speckle pairs on the detector."""
    amplitude = np.sqrt(pattern.intensity).ravel()
    phase = pattern.phase_rad.ravel()
    out = np.empty(len(steps))
    for i, step in enumerate(steps):
        a = overlap_areas(pattern, geometry, int(step))
        on = a > 0
        w = a[on] * amplitude[on]
        th = phase[on]
        out[i] = np.sqrt(np.sum(np.outer(w, w) * np.cos(th[:, None] - th[None, :])))
    return out


def brute_force_xi(
    pattern: SpecklePattern,
    geometry: SpeckleGeometry,
    first_step: int,
    n_steps: int,
    wavelength_m: float,
    reference_phase_rad: float = 0.0,
) -> np.ndarray:
    """Unfiltered xi (Eqs. 9-10) at steps first_step + 1 ... first_step + n_steps - 1 [m/s]."""
    steps = np.arange(first_step, first_step + n_steps)
    theta = brute_force_theta(pattern, geometry, steps, reference_phase_rad)
    delta = np.diff(theta)
    delta = (delta + 0.5 * np.pi) % np.pi - 0.5 * np.pi  # |Delta theta_M| < pi/2
    return wavelength_m / (4.0 * np.pi) * delta / geometry.step_s
