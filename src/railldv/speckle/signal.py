"""A simulated train-borne LDV signal of one sleeper: vibration plus speckle noise."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railldv.config import RailLdvConfig
from railldv.errors import InputSignalError
from railldv.speckle.pattern import TaskKey
from railldv.speckle.simulate import simulate_speckle
from railldv.units import check_positive, check_speed_kmh


@dataclass(frozen=True)
class SimulatedLdvSignal:
    """Ground truth of a simulated LDV signal: ``signal = vibration + noise``.

    Attributes
    ----------
    vibration
        The sleeper's velocity fragment seen by the LDV (Eq. 6) [m/s].
    noise
        Speckle noise xi(t) of the same length (Eq. 9 after the front end) [m/s].
    fs_hz, speed_kmh
        Sampling rate [Hz] and vehicle speed [km/h].
    """

    vibration: np.ndarray
    noise: np.ndarray
    fs_hz: float
    speed_kmh: float

    @property
    def signal(self) -> np.ndarray:
        """The LDV signal x_0(t) = vibration + speckle noise [m/s]."""
        return self.vibration + self.noise

    @property
    def time_s(self) -> np.ndarray:
        """Sample times k / fs from the fragment's start [s]."""
        return np.arange(self.vibration.size) / self.fs_hz


def add_speckle_noise(
    vibration: np.ndarray,
    config: RailLdvConfig,
    speed_kmh: float,
    *,
    fs_hz: float | None = None,
    seed: int = 0,
    task: TaskKey = 0,
) -> SimulatedLdvSignal:
    """Add speckle noise to one sleeper's Eq. 6 velocity fragment.

    Parameters
    ----------
    vibration
        1-D finite array at ``fs_hz`` [m/s].
    config, speed_kmh
        As for :func:`railldv.simulate_speckle`.
    fs_hz
        Sampling rate of ``vibration`` (default ``config.ldv.sampling_rate_hz``) [Hz].
    seed, task
        Random streams of the noise; use the sleeper index as ``task`` so that every
        sleeper sees its own surface.

    Raises
    ------
    InputSignalError
        ``vibration`` is not 1-D, empty or not finite.
    """
    fs = check_positive("fs_hz", config.ldv.sampling_rate_hz if fs_hz is None else fs_hz)
    speed = check_speed_kmh(speed_kmh)
    vib = np.asarray(vibration, dtype=float)
    if vib.ndim != 1 or vib.size == 0:
        raise InputSignalError(
            f"vibration must be a non-empty 1-D array, got shape {vib.shape}"
        )
    if not np.all(np.isfinite(vib)):
        raise InputSignalError("vibration contains NaN or infinite values")
    # Exactly vib.size samples: duration (size) / fs rounds back to size.
    noise = simulate_speckle(config, speed, vib.size / fs, fs_hz=fs, seed=seed, task=task)
    vib = vib.copy()
    vib.setflags(write=False)
    noise.setflags(write=False)
    return SimulatedLdvSignal(vibration=vib, noise=noise, fs_hz=fs, speed_kmh=speed)
