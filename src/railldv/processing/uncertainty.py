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
from dataclasses import dataclass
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
#: Differences beyond this many standard deviations are not fused (a ~0.3 % chance for noise).
FUSION_GATE = 3.0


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


def sequence_outliers(times_s: np.ndarray, sigma_s: float, *, gate: float = FUSION_GATE
                      ) -> np.ndarray:
    """Times that disagree with their neighbours' smooth passage (bool per time).

    Each time is compared with the cubic through the two before and the two after it,
    ``(-t[i-2] + 4 t[i-1] + 4 t[i+1] - t[i+2]) / 6``; the difference is a sixth of the
    fourth difference at ``i``, with variance ``70 / 36 sigma^2`` under white jitter
    ``sigma``. Beyond ``gate`` of its standard deviations the time is an outlier (a
    detector that slipped, or a missed neighbour); the two times at each end, which
    cannot be checked, count as outliers.
    """
    t = np.asarray(times_s, float)
    out = np.ones(t.shape, bool)
    if t.size > _DIFFERENCE_ORDER:
        residual = np.diff(t, n=_DIFFERENCE_ORDER) / 6.0
        limit = gate * float(sigma_s) * math.sqrt(_DIFFERENCE_GAIN / 36.0)
        out[2:-2] = np.abs(residual) > limit
    return out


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


@dataclass(frozen=True, eq=False)
class FusedCentres:
    """Centre times [s] after the fusion, their standard deviations [s], and which were fused."""

    centre_times_s: np.ndarray
    sigma_s: np.ndarray
    fused: np.ndarray  # bool: an LDV passage was combined (else the camera centre alone)


def fuse_centre_times(camera_times_s: np.ndarray, camera_sigma_s: np.ndarray,
                      ldv_times_s: np.ndarray, ldv_sigma_s: float | np.ndarray, *,
                      gate: float = FUSION_GATE, with_neighbours: bool = False
                      ) -> FusedCentres:
    """Inverse-variance combination of two independent estimates of each centre time.

    ``t = (t_c / s_c^2 + t_l / s_l^2) / (1 / s_c^2 + 1 / s_l^2)`` with variance
    ``(1 / s_c^2 + 1 / s_l^2)^-1``. A sleeper keeps the camera centre alone where its
    LDV time is NaN (no passage matched) or disagrees by more than ``gate`` standard
    deviations of the difference, ``sqrt(s_c^2 + s_l^2)`` (a wrong match or a detector
    outlier, not noise of the assumed size). ``with_neighbours``: a sleeper is fused only
    if the sleepers before and after it pass too (a detector's errors come in runs: one
    that follows a wrong chain of maxima is wrong over several sleepers, and its
    members in the middle of the run can happen to fall inside the gate).
    """
    t_c, s_c = np.asarray(camera_times_s, float), np.asarray(camera_sigma_s, float)
    t_l = np.asarray(ldv_times_s, float)
    s_l = np.broadcast_to(np.asarray(ldv_sigma_s, float), t_l.shape)
    if not (t_c.shape == s_c.shape == t_l.shape) or t_c.ndim != 1:
        raise InputSignalError("camera times, their sigmas and the LDV times must be equal "
                               "1-D arrays")
    if np.any(~np.isfinite(s_c) | (s_c < 0)) or np.any(~np.isfinite(s_l) | (s_l < 0)):
        raise InputSignalError("centre time uncertainties must be finite and >= 0")
    if not gate > 0:
        raise InputSignalError("the fusion gate must be > 0")
    v_c, v_l = s_c * s_c, s_l * s_l
    total = v_c + v_l
    with np.errstate(invalid="ignore"):
        fused = (np.isfinite(t_l) & (total > 0)
                 & (np.abs(t_l - t_c) <= gate * np.sqrt(total)))
    if with_neighbours and fused.size > 1:
        fused = fused & np.r_[fused[1], fused[:-1]] & np.r_[fused[1:], fused[-2]]
    # camera gain v_c / (v_c + v_l): the share of the difference the LDV time moves it by
    gain = np.divide(v_c, total, out=np.zeros_like(total), where=fused)
    times = np.where(fused, t_c + gain * np.where(fused, t_l - t_c, 0.0), t_c)
    sigma = np.where(fused, np.sqrt(np.divide(v_c * v_l, total, out=np.zeros_like(total),
                                              where=fused)), s_c)
    return FusedCentres(times, sigma, fused)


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


def camera_time_sigma_s(rec: Recording, sync: ClockSync) -> tuple[float, np.ndarray]:
    """(camera jitter [s], time uncertainty of each camera centre on the LDV clock [s]).

    ``sqrt(sigma_sync^2 + sigma_cam^2)``: the clock map's error at the sleeper's camera
    time and the detection jitter of the camera's sleeper times, independent.
    """
    jitter = camera_jitter_s(rec.camera_sleeper_times_s)
    sync_sigma = sync_time_sigma_s(rec.camera_reference_times_s, sync.residuals_s,
                                   rec.camera_sleeper_times_s,
                                   drift_fitted=sync.method == "offset+drift")
    return jitter, np.sqrt(sync_sigma * sync_sigma + jitter * jitter)


def recording_centre_uncertainty(rec: Recording, sync: ClockSync, centres: np.ndarray,
                                 speeds: np.ndarray, lab: bool,
                                 time_sigma_s: np.ndarray | None = None
                                 ) -> tuple[float, np.ndarray]:
    """(camera jitter [s], position uncertainty of each centre [m]) of a recording.

    ``centres`` and ``speeds`` are the LDV-clock centre times and speeds; ``lab``: the
    centres come from the encoder on the LDV clock (no clock map, jitter of those times).
    ``time_sigma_s``: the time uncertainty of each centre when it is already known (the
    camera centres fused with the LDV-found passages, :func:`fuse_centre_times`); the
    position uncertainty is then ``v time_sigma_s``.
    """
    if lab:
        return camera_jitter_s(centres), centre_position_sigma_m(
            speeds, np.zeros_like(centres), camera_jitter_s(centres))
    jitter, camera_sigma = camera_time_sigma_s(rec, sync)
    sigma_t = camera_sigma if time_sigma_s is None else np.asarray(time_sigma_s, float)
    return jitter, np.asarray(speeds, float) * sigma_t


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
