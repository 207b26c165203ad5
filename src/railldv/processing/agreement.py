"""How sleeper centres found one way agree with reference ones (the camera's, or a truth).

Used by the camera-free check beside a camera (:mod:`railldv.processing.centres`) and
by the evaluation against synthetic truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railldv.errors import InputSignalError


@dataclass(frozen=True)
class PassageAgreement:
    """How sleeper centres found one way agree with reference centres (camera or truth).

    A reference sleeper is *found* when a centre lies within a quarter of its local
    pitch time; ``n_extra`` counts found centres inside the reference run that match
    no reference sleeper. Errors are over the found sleepers: |time| [s] and
    |speed / reference speed - 1| [-].
    """

    n_reference: int
    n_found: int
    n_extra: int
    median_abs_time_error_s: float
    p95_abs_time_error_s: float
    median_abs_speed_error: float
    p95_abs_speed_error: float

    @property
    def found_fraction(self) -> float:
        return self.n_found / self.n_reference if self.n_reference else math.nan


def compare_passages(times_s: np.ndarray, speeds_m_s: np.ndarray,
                     reference_times_s: np.ndarray,
                     reference_speeds_m_s: np.ndarray) -> PassageAgreement:
    """Match found sleeper centres to reference ones (one clock) and measure the errors."""
    found, ref = np.asarray(times_s, float), np.asarray(reference_times_s, float)
    speeds, ref_v = np.asarray(speeds_m_s, float), np.asarray(reference_speeds_m_s, float)
    if ref.size < 2 or found.size < 1:
        raise InputSignalError("comparing passages needs >= 2 reference and >= 1 found sleepers")
    tolerance = 0.25 * np.gradient(ref)
    right = np.searchsorted(found, ref).clip(1, max(found.size - 1, 1))
    left = right - 1 if found.size > 1 else np.zeros_like(right)
    right = right if found.size > 1 else np.zeros_like(right)
    nearest = np.where(np.abs(found[left] - ref) <= np.abs(found[right] - ref), left, right)
    error = found[nearest] - ref
    ok = np.abs(error) <= tolerance
    inside = (found >= ref[0] - 2 * tolerance[0]) & (found <= ref[-1] + 2 * tolerance[-1])
    n_extra = int(inside.sum() - np.unique(nearest[ok]).size)
    t_err = np.abs(error[ok])
    v_err = np.abs(speeds[nearest[ok]] / ref_v[ok] - 1)

    def stat(x: np.ndarray, q: float) -> float:
        return float(np.percentile(x, q)) if x.size else math.nan

    return PassageAgreement(
        n_reference=int(ref.size), n_found=int(ok.sum()), n_extra=max(n_extra, 0),
        median_abs_time_error_s=stat(t_err, 50), p95_abs_time_error_s=stat(t_err, 95),
        median_abs_speed_error=stat(v_err, 50), p95_abs_speed_error=stat(v_err, 95))
