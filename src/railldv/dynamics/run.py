"""``TrackRun``: the result of one simulated wheel pass.

Files: :func:`railldv.write_track_run` and :func:`railldv.read_track_run`
(:mod:`railldv.synthetic.trackrun`); this floor does no file I/O.
"""

from __future__ import annotations

import importlib
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from railldv.config import RailLdvConfig
from railldv.dynamics.model import Supports
from railldv.errors import InvalidParameterError
from railldv.units import kmh_to_ms


class SleeperSignal(NamedTuple):
    """A sleeper's velocity record: times t [s] and velocity [m/s]."""

    t: np.ndarray
    velocity: np.ndarray


@dataclass(frozen=True, eq=False)
class TrackRun:
    """One wheel pass at constant speed; SI units, z positive downward.

    Per-step arrays have length n_t (time base t = n dt); per-sleeper arrays
    are (n_t, n_rec) with columns the sleepers in ``recorded_sleepers``
    (all sleepers unless the run asked for fewer).
    """

    config: RailLdvConfig
    seed: int
    speed_kmh: float
    t: np.ndarray  #: time [s]
    x_contact: np.ndarray  #: contact position x_c = x_0 + v t [m]
    contact_force: np.ndarray  #: F_c (Eq. 5) [N]
    wheel_displacement: np.ndarray  #: z_w [m]
    vehicle_displacement: np.ndarray  #: z_v [m]
    irregularity: np.ndarray  #: z_e at the contact point [m]
    rail_displacement_contact: np.ndarray  #: z_r(x_c) under the wheel [m]
    rail_displacement: np.ndarray  #: z_r(x_si) at recorded sleepers [m]
    sleeper_displacement: np.ndarray  #: z_si [m]
    sleeper_velocity: np.ndarray  #: dz_si/dt [m/s]
    recorded_sleepers: np.ndarray  #: 0-based sleeper index of each column
    sleeper_positions: np.ndarray  #: x_si of all sleepers [m]
    ldv_velocity: np.ndarray  #: Eq. 6 velocity, NaN where the spot is on no sleeper [m/s]
    ldv_sleeper: np.ndarray  #: sleeper under the spot, -1 where none
    supports: Supports  #: per-sleeper k_r, c_r, k_s, c_s actually used

    @property
    def defects(self) -> tuple:
        """The track's support defects (ground truth): ``config.track.defects``."""
        return self.config.track.defects

    @property
    def speed_m_s(self) -> float:
        return kmh_to_ms(self.speed_kmh)

    @property
    def n_modes(self) -> int:
        """Rail modes the model used (``rail.n_modes``, "auto" resolved)."""
        from railldv.dynamics.convergence import resolve_n_modes

        return resolve_n_modes(self.config)

    @property
    def clean_sleepers(self) -> np.ndarray:
        """Sleepers whose response window is free of rail-end and entry effects
        (:mod:`railldv.dynamics.entry`); empty for the paper's start at the rail end."""
        from railldv.dynamics.entry import clean_sleepers

        return clean_sleepers(self.config, self.speed_kmh)

    @property
    def time_step_s(self) -> float:
        return self.config.simulation.time_step_s

    @property
    def ldv_position(self) -> np.ndarray:
        """Laser spot position x_c + Delta x [m]."""
        return self.x_contact + self.config.ldv.laser_wheel_offset_m

    def column(self, sleeper: int) -> int:
        """Column of sleeper ``sleeper`` in the per-sleeper arrays."""
        self._check_sleeper(sleeper)
        hits = np.flatnonzero(self.recorded_sleepers == sleeper)
        if hits.size == 0:
            raise InvalidParameterError(
                f"sleeper {sleeper} was not recorded in this run (recorded: "
                f"{self.recorded_sleepers.tolist()}); simulate with sleepers=None or include it"
            )
        return int(hits[0])

    def fragment(self, sleeper: int) -> SleeperSignal:
        """What the LDV measures on ``sleeper`` (Eq. 6), at the integrator's time base."""
        self._check_sleeper(sleeper)
        on = self.ldv_sleeper == sleeper
        return SleeperSignal(self.t[on], self.ldv_velocity[on])

    def response_window(self, sleeper: int, half_width: float | None = None) -> SleeperSignal:
        """The sleeper's full velocity response while the wheel is within +/- half_width of it.

        ``half_width`` [m] defaults to 1.5 sleeper spacings (Section 5.1).
        """
        col = self.column(sleeper)
        if half_width is None:
            half_width = 1.5 * self.config.track.sleeper_spacing_m
        try:
            half_width = float(half_width)
        except (TypeError, ValueError):
            raise InvalidParameterError(
                f"half_width must be a number, got {half_width!r}"
            ) from None
        if not np.isfinite(half_width) or half_width <= 0:
            raise InvalidParameterError(f"half_width must be finite and > 0 m, got {half_width}")
        near = np.abs(self.x_contact - self.sleeper_positions[sleeper]) <= half_width
        return SleeperSignal(self.t[near], self.sleeper_velocity[near, col])

    def _check_sleeper(self, sleeper: int) -> None:
        n = self.sleeper_positions.size
        if isinstance(sleeper, bool) or not isinstance(sleeper, int | np.integer):
            raise InvalidParameterError(f"sleeper must be an integer index, got {sleeper!r}")
        if not 0 <= sleeper < n:
            raise InvalidParameterError(f"sleeper index {sleeper} is outside 0..{n - 1}")

    # ------------------------------------------------ storage (deprecated forwarders)
    def to_hdf5(self, path: str | os.PathLike) -> Path:
        """Deprecated: use :func:`railldv.write_track_run` (removed in railldv 0.3)."""
        _deprecated("TrackRun.to_hdf5(path)", "write_track_run(run, path)")
        return importlib.import_module(_STORAGE).write_track_run(self, path)

    @classmethod
    def from_hdf5(cls, path: str | os.PathLike) -> TrackRun:
        """Deprecated: use :func:`railldv.read_track_run` (removed in railldv 0.3)."""
        _deprecated("TrackRun.from_hdf5(path)", "read_track_run(path)")
        return importlib.import_module(_STORAGE).read_track_run(path)


# The models do no file I/O: storage lives above them (railldv.synthetic.trackrun, on
# railldv.io), found by name so that this floor does not depend on it.
_STORAGE = "railldv.synthetic.trackrun"


def _deprecated(old: str, new: str) -> None:
    warnings.warn(f"{old} is deprecated and goes in railldv 0.3; use railldv.{new} "
                  f"(from {_STORAGE})", DeprecationWarning, stacklevel=3)
