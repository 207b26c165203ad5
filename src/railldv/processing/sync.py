"""Camera-to-LDV clock synchronisation from reference objects (Section 4).

The camera and the LDV acquisition run on separate clocks. The paper aligns
them with unique track objects (joints, crossings) seen in both records and
averages the alignments: ``t_ldv = t_cam + offset`` with the offset the mean
of the per-object differences. Over long runs the clocks also drift apart, so
with three or more references we fit, by least squares,

    t_ldv = offset_s + (1 + drift) * t_cam

and report the residuals; a residual above the tolerance (a mis-identified or
mis-paired reference, or a clock that is not linear) raises a
:class:`SyncWarning` and sets ``ClockSync.exceeds_tolerance``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from railldv.errors import InputSignalError
from railldv.metrics import nan_rms

#: Default largest acceptable |residual| [s]: 2 ms is 1 cm of track at 18 km/h,
#: a small fraction of a sleeper width (0.22 m field, 0.04 m V-Track).
DEFAULT_TOLERANCE_S = 2e-3


class SyncWarning(UserWarning):
    """The reference objects do not agree with the fitted clock model within tolerance."""


@dataclass(frozen=True)
class ClockSync:
    """Fitted clock map ``t_ldv = offset_s + (1 + drift) * t_cam``.

    Attributes
    ----------
    offset_s
        LDV time at camera time 0 [s].
    drift
        Relative rate error of the camera clock [s/s] (0 for the paper's mean offset).
    method
        ``"mean-offset"`` (Section 4) or ``"offset+drift"`` (least squares).
    residuals_s
        ``t_ldv_ref - camera_to_ldv(t_cam_ref)`` per reference object [s].
    tolerance_s
        Threshold on ``max |residual|`` [s].
    """

    offset_s: float
    drift: float
    method: Literal["mean-offset", "offset+drift"]
    residuals_s: np.ndarray
    tolerance_s: float

    @property
    def rms_residual_s(self) -> float:
        """RMS of the residuals [s]."""
        return nan_rms(self.residuals_s)

    @property
    def max_abs_residual_s(self) -> float:
        """Largest |residual| [s]."""
        return float(np.max(np.abs(self.residuals_s)))

    @property
    def exceeds_tolerance(self) -> bool:
        """True when some reference is further than ``tolerance_s`` from the fit."""
        return self.max_abs_residual_s > self.tolerance_s

    def camera_to_ldv(self, camera_times_s: np.ndarray | float) -> np.ndarray:
        """Map camera-clock times to the LDV clock [s]."""
        return self.offset_s + (1.0 + self.drift) * np.asarray(camera_times_s, float)

    def ldv_to_camera(self, ldv_times_s: np.ndarray | float) -> np.ndarray:
        """Map LDV-clock times to the camera clock [s]."""
        return (np.asarray(ldv_times_s, float) - self.offset_s) / (1.0 + self.drift)

    def summary(self) -> str:
        """One line for logs and the CLI."""
        return (f"{self.method}: offset {self.offset_s * 1e3:.3f} ms, drift "
                f"{self.drift * 1e6:.2f} ppm, max |residual| "
                f"{self.max_abs_residual_s * 1e3:.3f} ms over {len(self.residuals_s)} "
                "references")


def _check_references(camera_ref_s: np.ndarray, ldv_ref_s: np.ndarray) -> None:
    if camera_ref_s.ndim != 1 or ldv_ref_s.ndim != 1:
        raise InputSignalError("reference times must be 1-D arrays")
    if len(camera_ref_s) != len(ldv_ref_s):
        raise InputSignalError(
            f"{len(camera_ref_s)} camera reference times but {len(ldv_ref_s)} LDV reference "
            "times; each reference object needs a time in both clocks"
        )
    if len(camera_ref_s) < 2:
        raise InputSignalError(
            f"synchronisation needs at least 2 reference objects (joints, crossings) seen "
            f"in both the camera and the LDV records; got {len(camera_ref_s)}"
        )
    for name, arr in (("camera", camera_ref_s), ("LDV", ldv_ref_s)):
        if not np.all(np.isfinite(arr)):
            raise InputSignalError(f"{name} reference times contain NaN or inf")
        if np.any(np.diff(arr) <= 0):
            raise InputSignalError(f"{name} reference times must increase strictly")


def synchronise(camera_ref_s: np.ndarray, ldv_ref_s: np.ndarray, *,
                fit_drift: bool | None = None,
                tolerance_s: float = DEFAULT_TOLERANCE_S) -> ClockSync:
    """Fit the camera-to-LDV clock map from reference objects seen in both clocks.

    Parameters
    ----------
    camera_ref_s, ldv_ref_s
        Times of the same reference objects in the camera and LDV clocks [s].
    fit_drift
        None (default): fit offset and drift when there are >= 3 references,
        else the paper's mean offset. False: mean offset always. True: requires
        >= 3 references (with 2 the drift would fit exactly and leave no residual
        to check it by).
    tolerance_s
        Largest acceptable |residual| [s]; above it a :class:`SyncWarning` is issued.

    Raises
    ------
    InputSignalError
        Fewer than 2 references, unequal counts, NaN, or times out of order.
    """
    cam = np.asarray(camera_ref_s, float)
    ldv = np.asarray(ldv_ref_s, float)
    _check_references(cam, ldv)
    if not tolerance_s > 0:
        raise InputSignalError(f"tolerance_s must be > 0, got {tolerance_s!r}")
    use_drift = len(cam) >= 3 if fit_drift is None else fit_drift
    if use_drift and len(cam) < 3:
        raise InputSignalError(
            f"fitting clock drift needs at least 3 reference objects; got {len(cam)}"
        )
    if use_drift:
        # Centre the camera times so the two unknowns are well conditioned.
        centre = float(np.mean(cam))
        design = np.column_stack([np.ones_like(cam), cam - centre])
        (level, drift), *_ = np.linalg.lstsq(design, ldv - cam, rcond=None)
        offset = float(level - drift * centre)
        method: Literal["mean-offset", "offset+drift"] = "offset+drift"
    else:
        offset, drift, method = float(np.mean(ldv - cam)), 0.0, "mean-offset"
    residuals = ldv - (offset + (1.0 + drift) * cam)
    result = ClockSync(offset, float(drift), method, residuals, float(tolerance_s))
    if result.exceeds_tolerance:
        worst = int(np.argmax(np.abs(residuals)))
        warnings.warn(
            f"clock synchronisation: reference {worst} is {residuals[worst] * 1e3:+.3f} ms "
            f"from the {method} fit (tolerance {tolerance_s * 1e3:.3f} ms); check that the "
            "reference objects are identified and paired correctly",
            SyncWarning,
            stacklevel=2,
        )
    return result
