"""``TrackRun``: the result of one simulated wheel pass, with HDF5 storage."""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from pydantic import ValidationError

from railldv.config import RailLdvConfig
from railldv.dynamics.model import SUPPORT_FIELDS, Supports
from railldv.errors import InvalidParameterError, RecordingError, format_validation_error
from railldv.fileio import atomic_path
from railldv.provenance import package_version
from railldv.units import kmh_to_ms

FORMAT_NAME = "railldv.TrackRun"
FORMAT_VERSION = 1

# per-step series (n_t,) and per-step-per-recorded-sleeper series (n_t, n_rec)
_SERIES = (
    "t", "x_contact", "contact_force", "wheel_displacement", "vehicle_displacement",
    "irregularity", "rail_displacement_contact", "ldv_velocity", "ldv_sleeper",
)
_SLEEPER_SERIES = ("rail_displacement", "sleeper_displacement", "sleeper_velocity")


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
    def speed_m_s(self) -> float:
        return kmh_to_ms(self.speed_kmh)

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

    # ------------------------------------------------------------------ HDF5
    def to_hdf5(self, path: str | os.PathLike) -> Path:
        """Write the run to ``path`` (atomically), with the resolved config and version."""
        import h5py

        with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT_NAME
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["railldv_version"] = package_version()
            f.attrs["config_toml"] = self.config.to_toml()
            f.attrs["seed"] = int(self.seed)
            f.attrs["speed_kmh"] = float(self.speed_kmh)
            for name in (*_SERIES, *_SLEEPER_SERIES, "recorded_sleepers", "sleeper_positions"):
                f.create_dataset(name, data=getattr(self, name))
            group = f.create_group("supports")
            for name in SUPPORT_FIELDS:
                group.create_dataset(name, data=getattr(self.supports, name))
        return Path(path)

    @classmethod
    def from_hdf5(cls, path: str | os.PathLike) -> TrackRun:
        """Read a run written by :meth:`to_hdf5`; anything else raises RecordingError."""
        import h5py

        path = Path(path)
        try:
            f = h5py.File(path, "r")
        except (OSError, ValueError) as exc:
            raise RecordingError(f"{path}: not a readable HDF5 file ({exc})") from None
        with f:
            if f.attrs.get("format") != FORMAT_NAME:
                raise RecordingError(f"{path}: not a railldv TrackRun file (attribute 'format')")
            attrs = {k: _attr(f, path, k) for k in ("config_toml", "seed", "speed_kmh")}
            config = _parse_config(path, attrs["config_toml"])
            arrays = {n: _dataset(f, path, n) for n in
                      (*_SERIES, *_SLEEPER_SERIES, "recorded_sleepers", "sleeper_positions")}
            supports = Supports(*(_dataset(f, path, f"supports/{n}") for n in SUPPORT_FIELDS))
        run = cls(config=config, seed=int(attrs["seed"]), speed_kmh=float(attrs["speed_kmh"]),
                  supports=supports, **arrays)
        _check_shapes(run, path)
        return run


def _attr(f, path: Path, name: str):
    if name not in f.attrs:
        raise RecordingError(f"{path}: missing attribute '{name}'")
    value = f.attrs[name]
    return value.decode() if isinstance(value, bytes) else value


def _dataset(f, path: Path, name: str) -> np.ndarray:
    if name not in f:
        raise RecordingError(f"{path}: missing dataset '{name}'")
    data = f[name][()]
    if not isinstance(data, np.ndarray) or data.dtype.kind not in "fiu":
        raise RecordingError(f"{path}: dataset '{name}' is not a numeric array")
    return data


def _parse_config(path: Path, text: str) -> RailLdvConfig:
    try:
        return RailLdvConfig.model_validate(tomllib.loads(str(text)))
    except tomllib.TOMLDecodeError as exc:
        raise RecordingError(
            f"{path}: attribute 'config_toml' is not a valid config ({exc})"
        ) from None
    except ValidationError as exc:
        raise RecordingError(format_validation_error(
            exc, f"{path}: attribute 'config_toml' is not a valid config")) from None


def _check_shapes(run: TrackRun, path: Path) -> None:
    n_t = run.t.shape[0] if run.t.ndim == 1 else -1
    n_rec = run.recorded_sleepers.shape[0]
    for name in _SERIES:
        if getattr(run, name).shape != (n_t,):
            raise RecordingError(f"{path}: dataset '{name}' has shape "
                                 f"{getattr(run, name).shape}, expected ({n_t},)")
    for name in _SLEEPER_SERIES:
        if getattr(run, name).shape != (n_t, n_rec):
            raise RecordingError(f"{path}: dataset '{name}' has shape "
                                 f"{getattr(run, name).shape}, expected ({n_t}, {n_rec})")
    n_s = run.config.track.n_sleepers
    for field in ("sleeper_positions", *(f"supports/{n}" for n in SUPPORT_FIELDS)):
        obj = run.supports if field.startswith("supports/") else run
        value = getattr(obj, field.split("/")[-1])
        if value.shape != (n_s,):
            raise RecordingError(f"{path}: dataset '{field}' has shape {value.shape}, "
                                 f"expected ({n_s},)")

