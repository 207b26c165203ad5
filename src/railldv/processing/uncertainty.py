"""Position uncertainty of each sleeper centre, and the adaptive offset-weight width.

Section 5.3 of the paper spreads Gaussian weights over offset segments to absorb
synchronisation error, with a fixed width (1 % of the peak at the neighbouring
sleepers). The error it guards against is one railldv measures, so here the
width follows it:

- **clock map** (:func:`sync_time_sigma_s`): the standard error of the fitted
  camera-to-LDV map at each sleeper's camera time, from the residuals of the
  reference objects (least squares: ``s^2 (1/r + (t - t_mean)^2 / S_tt)`` with
  ``s^2 = sum(res^2) / (r - 2)`` for the offset+drift fit, ``s^2 / r`` with
  ``r - 1`` degrees of freedom for the mean offset);
- **camera jitter** (:func:`camera_jitter_s`): the detection noise of the sleeper
  times, estimated from the sequence itself. With uniform spacing the times are a
  smooth function of the sleeper number; the fourth difference
  ``t[i-2] - 4 t[i-1] + 6 t[i] - 4 t[i+1] + t[i+2]`` removes a cubic trend (the
  speed profile over five sleepers) and has variance ``70 sigma^2`` under white
  jitter; a median absolute value makes it robust to a missed sleeper;
- **speed**: the time uncertainty becomes a position one, ``sigma_x = v sigma_t``.

The weight width (:func:`adaptive_sigma_m`) combines ``factor * sigma_x`` with
the paper's width like two independent precisions,
``sigma_w = (1 / (factor sigma_x)^2 + 1 / sigma_paper^2)^(-1/2)``: it tends to 0
(the centre segment alone) when the centre is known well and to the paper's
width when it is not.

The segments are also shortened by a margin ``factor_w * sigma_x`` at both ends
(:func:`window_margin_m`): a full-width window ``d / v`` placed ``e`` off the true
centre holds ``|e|`` of ballast, a window shortened by the margin stays on the
sleeper for ``|e| <= margin`` and sees the same surface in the middle of the
sleeper. Measured (``tools/eval_weighting.py``, training seeds) this beat both
the full window and several shorter windows averaged over the surely-on span.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from railldv.errors import InputSignalError
from railldv.processing.sync import ClockSync
from railldv.recording import Recording

#: 1.4826 * median(|x|) is the standard deviation of a normal x.
_MAD_TO_SIGMA = 1.482602218505602
#: Order of the differences, and their variance gain on white noise (1 + 16 + 36 + 16 + 1).
_DIFFERENCE_ORDER = 4
_DIFFERENCE_GAIN = 70.0


def camera_jitter_s(sleeper_times_s: np.ndarray) -> float:
    """Robust standard deviation of the detection noise in successive sleeper times [s].

    Assumes a uniform sleeper spacing and a speed that changes smoothly over a few
    sleepers (see the module docstring); with fewer than 5 times it returns 0.
    """
    t = np.asarray(sleeper_times_s, float)
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise InputSignalError("sleeper times must be a finite 1-D array")
    if t.size <= _DIFFERENCE_ORDER:
        return 0.0
    diff = np.diff(t, n=_DIFFERENCE_ORDER)
    return float(_MAD_TO_SIGMA * np.median(np.abs(diff)) / math.sqrt(_DIFFERENCE_GAIN))


def sync_time_sigma_s(camera_reference_times_s: np.ndarray, residuals_s: np.ndarray,
                      camera_times_s: np.ndarray, *, drift_fitted: bool) -> np.ndarray:
    """Standard error of the clock map at ``camera_times_s`` from the reference residuals [s].

    ``residuals_s`` are those of :class:`~railldv.processing.sync.ClockSync` (LDV
    reference time minus mapped camera reference time). With no degree of freedom
    left (two references and a drift fit) the error is unknown and taken as 0.
    """
    refs = np.asarray(camera_reference_times_s, float)
    res = np.asarray(residuals_s, float)
    t = np.asarray(camera_times_s, float)
    if refs.shape != res.shape or refs.ndim != 1:
        raise InputSignalError("reference times and residuals must be equal 1-D arrays")
    r = refs.size
    dof = r - (2 if drift_fitted else 1)
    if dof < 1:
        return np.zeros(t.shape)
    s2 = float(np.sum(res * res)) / dof
    variance = np.full(t.shape, s2 / r)
    if drift_fitted:
        centred = refs - refs.mean()
        variance = variance + s2 * (t - refs.mean()) ** 2 / float(np.sum(centred * centred))
    return np.sqrt(variance)


def centre_position_sigma_m(speeds_m_s: np.ndarray, sync_sigma_s: np.ndarray,
                            jitter_s: float) -> np.ndarray:
    """Position uncertainty of each sleeper centre, ``v sqrt(sigma_sync^2 + sigma_cam^2)`` [m]."""
    sync = np.asarray(sync_sigma_s, float)
    return np.asarray(speeds_m_s, float) * np.sqrt(sync * sync + float(jitter_s) ** 2)


def adaptive_sigma_m(position_sigma_m: np.ndarray, paper_sigma_m: float,
                     factor: float = 1.0) -> np.ndarray:
    """Weight width from the position uncertainty, capped smoothly by the paper's [m].

    ``(1 / (factor sigma_x)^2 + 1 / sigma_paper^2)^(-1/2)``: 0 for a centre known
    exactly, the paper's width for one not known at all.
    """
    if not (factor > 0 and paper_sigma_m > 0):
        raise InputSignalError("factor and paper_sigma_m must be > 0")
    scaled = factor * np.asarray(position_sigma_m, float)
    if np.any(~np.isfinite(scaled) | (scaled < 0)):
        raise InputSignalError("position uncertainties must be finite and >= 0")
    return scaled * paper_sigma_m / np.sqrt(scaled * scaled + paper_sigma_m ** 2)


def recording_centre_uncertainty(rec: Recording, sync: ClockSync, centres: np.ndarray,
                                 speeds: np.ndarray, lab: bool) -> tuple[float, np.ndarray]:
    """(camera jitter [s], position uncertainty of each centre [m]) of a recording.

    ``centres`` and ``speeds`` are the LDV-clock centre times and speeds; ``lab``: the
    centres come from the encoder on the LDV clock (no clock map, jitter of those times).
    """
    if lab:
        return camera_jitter_s(centres), centre_position_sigma_m(
            speeds, np.zeros_like(centres), camera_jitter_s(centres))
    jitter = camera_jitter_s(rec.camera_sleeper_times_s)
    sync_sigma = sync_time_sigma_s(rec.camera_reference_times_s, sync.residuals_s,
                                   rec.camera_sleeper_times_s,
                                   drift_fitted=sync.method == "offset+drift")
    return jitter, centre_position_sigma_m(speeds, sync_sigma, jitter)


def window_margin_m(position_sigma_m: np.ndarray, factor: float = 1.0) -> np.ndarray:
    """Margin cut off both ends of each segment, ``factor * sigma_x`` [m] (0: Eq. 6's d)."""
    if not factor >= 0:
        raise InputSignalError("the window margin factor must be >= 0")
    sigma = np.asarray(position_sigma_m, float)
    if np.any(~np.isfinite(sigma) | (sigma < 0)):
        raise InputSignalError("position uncertainties must be finite and >= 0")
    return factor * sigma


def adaptive_plan_arguments(position_sigma_m: np.ndarray, paper_sigma_m: float,
                            options: Any) -> dict[str, Any]:
    """The adaptive weighting's arguments of :func:`~railldv.processing.plan_segments`.

    ``options``: a :class:`~railldv.processing.options.ProcessOptions` (its
    ``uncertainty_factor``, ``min_relative_weight`` and ``window_margin_factor``).
    """
    return {"weight_sigma_m": adaptive_sigma_m(position_sigma_m, paper_sigma_m,
                                               options.uncertainty_factor),
            "min_relative_weight": options.min_relative_weight,
            "window_margin_m": window_margin_m(position_sigma_m,
                                               options.window_margin_factor)}
