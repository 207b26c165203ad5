"""Train speed per sleeper from successive sleeper-centre times (Fig. 9c-d, top).

With a uniform sleeper spacing d_s the laser spot is at ``x_i = i d_s`` at the
centre time ``t_i`` of sleeper ``i``; the speed at ``t_i`` is ``dx/dt`` there,
taken by the second-order finite difference on the non-uniform time grid
(``numpy.gradient``, central inside, one-sided at the two end sleepers; exact
for a constant acceleration). Timing noise sigma in the centre times gives a
relative speed error of about ``0.7 sigma / dt`` inside and ``2.5 sigma / dt``
at the two ends (``dt`` the time between sleepers). Speeds are km/h at the
interface and m/s inside.
"""

from __future__ import annotations

import numpy as np

from railldv.errors import InputSignalError
from railldv.units import KMH_PER_MS, check_positive


def _check_times(sleeper_times_s: np.ndarray) -> np.ndarray:
    t = np.asarray(sleeper_times_s, float)
    if t.ndim != 1 or len(t) < 2:
        raise InputSignalError(
            f"speed needs the centre times of at least 2 successive sleepers; got shape {t.shape}"
        )
    if not np.all(np.isfinite(t)):
        raise InputSignalError("sleeper centre times contain NaN or inf")
    if np.any(np.diff(t) <= 0):
        raise InputSignalError("sleeper centre times must increase strictly (train moving)")
    return t


def sleeper_speeds_m_s(sleeper_times_s: np.ndarray, sleeper_spacing_m: float) -> np.ndarray:
    """Speed of the laser spot at each sleeper centre [m/s].

    Parameters
    ----------
    sleeper_times_s
        Centre times of successive sleepers, any one clock [s].
    sleeper_spacing_m
        d_s, the (uniform) sleeper spacing [m].
    """
    t = _check_times(sleeper_times_s)
    spacing = check_positive("sleeper_spacing_m", sleeper_spacing_m)
    position = np.arange(len(t)) * spacing
    return np.gradient(position, t, edge_order=2 if len(t) >= 3 else 1)


def sleeper_speeds_kmh(sleeper_times_s: np.ndarray, sleeper_spacing_m: float) -> np.ndarray:
    """Speed of the laser spot at each sleeper centre [km/h] (the user-facing unit)."""
    return sleeper_speeds_m_s(sleeper_times_s, sleeper_spacing_m) * KMH_PER_MS


def interval_outliers(sleeper_times_s: np.ndarray, *, max_ratio: float = 1.5,
                      window: int = 5) -> np.ndarray:
    """Sleepers next to an interval that disagrees with its neighbours.

    A camera that misses a sleeper doubles one interval (and halves the speed
    estimate); a false detection halves it. An interval whose ratio to the
    median of the ``window`` intervals around it exceeds ``max_ratio`` (or is
    below ``1 / max_ratio``) marks both sleepers that bound it.

    Returns
    -------
    numpy.ndarray of bool, one per sleeper.
    """
    t = _check_times(sleeper_times_s)
    if not max_ratio > 1:
        raise InputSignalError(f"max_ratio must be > 1, got {max_ratio!r}")
    steps = np.diff(t)
    half = max(1, window // 2)
    flagged = np.zeros(len(t), bool)
    for i, step in enumerate(steps):
        local = np.median(steps[max(0, i - half): i + half + 1])
        ratio = step / local
        if ratio > max_ratio or ratio < 1.0 / max_ratio:
            flagged[i] = flagged[i + 1] = True
    return flagged
