"""TrackRun files: one simulated wheel pass in HDF5, written and read through ``railldv.io``.

The file holds the root attributes ``format`` (``"railldv.TrackRun"``),
``format_version``, ``railldv_version``, ``config_toml`` (the resolved configuration),
``seed`` and ``speed_kmh``; one dataset per :class:`~railldv.dynamics.TrackRun` array;
and the per-sleeper supports in the group ``supports``.

It lives on the floor that may import both the simulator (:mod:`railldv.dynamics`, which
does no file I/O) and the HDF5 layer (:mod:`railldv.io`, which imports no simulator).
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

from pydantic import ValidationError

from railldv.config import RailLdvConfig
from railldv.dynamics.model import SUPPORT_FIELDS, Supports
from railldv.dynamics.run import TrackRun
from railldv.errors import RecordingError, format_validation_error
from railldv.io.hdf5 import Hdf5File, write_datasets
from railldv.provenance import package_version

FORMAT_NAME = "railldv.TrackRun"
FORMAT_VERSION = 1

# per-step series (n_t,) and per-step-per-recorded-sleeper series (n_t, n_rec)
SERIES = (
    "t", "x_contact", "contact_force", "wheel_displacement", "vehicle_displacement",
    "irregularity", "rail_displacement_contact", "ldv_velocity", "ldv_sleeper",
)
SLEEPER_SERIES = ("rail_displacement", "sleeper_displacement", "sleeper_velocity")
_ARRAYS = (*SERIES, *SLEEPER_SERIES, "recorded_sleepers", "sleeper_positions")


def write_track_run(run: TrackRun, path: str | os.PathLike) -> Path:
    """Write ``run`` to ``path`` (atomically), with the resolved config and version."""
    attrs = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "railldv_version": package_version(),
        "config_toml": run.config.to_toml(),
        "seed": int(run.seed),
        "speed_kmh": float(run.speed_kmh),
    }
    datasets = {name: getattr(run, name) for name in _ARRAYS}
    datasets.update({f"supports/{name}": value for name, value in run.supports.as_dict().items()})
    return write_datasets(path, datasets, attrs=attrs)


def read_track_run(path: str | os.PathLike) -> TrackRun:
    """Read a run written by :func:`write_track_run`; anything else raises RecordingError."""
    path = Path(path)
    with Hdf5File(path) as f:
        if f.attrs().get("format") != FORMAT_NAME:
            raise RecordingError(f"{path}: not a railldv TrackRun file (attribute 'format' "
                                 f"is not {FORMAT_NAME!r}); write one with write_track_run")
        attrs = {key: f.attr(key) for key in ("config_toml", "seed", "speed_kmh")}
        config = _parse_config(path, attrs["config_toml"])
        arrays = {name: f.array(name) for name in _ARRAYS}
        supports = Supports(*(f.array(f"supports/{name}") for name in SUPPORT_FIELDS))
        if config.track.defects and any(d.kind == "void" for d in config.track.defects):
            supports = Supports(*(getattr(supports, n) for n in SUPPORT_FIELDS),
                                f.array("supports/support_gap_m"))
    run = TrackRun(config=config, seed=int(attrs["seed"]), speed_kmh=float(attrs["speed_kmh"]),
                   supports=supports, **arrays)
    _check_shapes(run, path)
    return run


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
    for name in SERIES:
        if getattr(run, name).shape != (n_t,):
            raise RecordingError(f"{path}: dataset '{name}' has shape "
                                 f"{getattr(run, name).shape}, expected ({n_t},)")
    for name in SLEEPER_SERIES:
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
