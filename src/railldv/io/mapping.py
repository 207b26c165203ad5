"""The import mapping: a small TOML file naming the source channels of a recording.

See ``docs/recording-format.md`` ("Import mapping") for the full description.
Example::

    recording_id = "rotterdam-A"
    [ldv]
    velocity = "LDV_vel"          # channel (CSV column, TDMS "group/channel", MAT variable,
                                  #   HDF5 dataset path)
    fs_hz = 100000                # or fs_from = "time" (a time channel or a scalar rate)
    units = "mm/s"
    scale = 5.0                   # raw value x scale is in `units` (e.g. 5 mm/s per V)
    reference_times = "joints_ldv"
    [camera]
    file = "camera.csv"           # another file, relative to the source's folder
    sleeper_times = "sleeper_centre"
    reference_times = "joints_cam"
    [track]
    sleeper_spacing_m = 0.6
    sleeper_width_m = 0.22

Without a ``[camera]`` section the recording is camera-free: ``railldv process``
finds the sleeper passages in the LDV signal (``ldv.signal_level`` helps).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from railldv.errors import ConfigError, format_validation_error
from railldv.io.registry import formats

#: Factor from each accepted unit to the canonical SI unit.
VELOCITY_FACTORS = {"m/s": 1.0, "mm/s": 1e-3, "um/s": 1e-6}
ACCELERATION_FACTORS = {"m/s^2": 1.0, "mm/s^2": 1e-3, "g": 9.80665}
TIME_FACTORS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
ANGLE_FACTORS = {"rad": 1.0, "deg": math.pi / 180.0, "rev": 2.0 * math.pi}


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class _Sampled(_Strict):
    """Common keys of a sampled channel."""

    file: str | None = Field(None, description="source file, relative to the main source")
    fs_hz: float | None = Field(None, gt=0, description="sampling rate [Hz]")
    fs_from: str | None = Field(
        None, description="a uniform time channel (fs = 1/dt, t0 = first time) or a "
        "one-value channel holding the rate in Hz"
    )
    time_units: Literal["s", "ms", "us"] = Field("s", description="units of fs_from times")
    scale: float = Field(1.0, description="raw value x scale is in `units`")

    @field_validator("scale")
    @classmethod
    def _scale(cls, value: float) -> float:
        if not math.isfinite(value) or value == 0:
            raise ValueError("must be finite and non-zero")
        return value

    @model_validator(mode="after")
    def _one_rate(self) -> _Sampled:
        if self.fs_hz is not None and self.fs_from is not None:
            raise ValueError("give fs_hz or fs_from, not both")
        return self


class LdvMap(_Sampled):
    velocity: str = Field(description="LDV velocity channel")
    units: Literal["m/s", "mm/s", "um/s"] = "m/s"
    reference_times: str | None = Field(
        None, description="reference-object times in the LDV clock (not needed when "
        "camera.from_encoder = true)"
    )
    reference_file: str | None = Field(None, description="file holding reference_times")
    reference_units: Literal["s", "ms", "us"] = "s"
    signal_level: str | None = Field(
        None, description="the detector's signal strength (same file and rate as velocity), "
        "helps the camera-free sleeper detection"
    )
    signal_level_scale: float = Field(1.0, gt=0, description="raw level x scale is the "
                                      "fraction of full scale (0-1)")


class CameraMap(_Strict):
    file: str | None = None
    sleeper_times: str | None = Field(None, description="sleeper-centre times, camera clock")
    reference_times: str | None = Field(None, description="reference times, camera clock")
    units: Literal["s", "ms", "us"] = "s"
    from_encoder: bool = Field(False, description="derive sleeper times from [encoder]")
    sleeper_chainage: str | None = Field(None, description="chainage of each sleeper [m]")

    @model_validator(mode="after")
    def _source(self) -> CameraMap:
        named = self.sleeper_times is not None or self.reference_times is not None
        if self.from_encoder and named:
            raise ValueError("from_encoder = true takes no sleeper_times/reference_times")
        if not self.from_encoder and (self.sleeper_times is None or self.reference_times is None):
            raise ValueError("name both sleeper_times and reference_times, or set "
                             "from_encoder = true")
        return self


class TrackMap(_Strict):
    sleeper_spacing_m: float = Field(gt=0)
    sleeper_width_m: float = Field(gt=0)
    chainage_start_m: float | None = Field(None, description="chainage of the first sleeper")
    direction: Literal[1, -1] = Field(1, description="+1: chainage grows along the run")

    @model_validator(mode="after")
    def _width(self) -> TrackMap:
        if self.sleeper_width_m >= self.sleeper_spacing_m:
            raise ValueError("sleeper_width_m must be smaller than sleeper_spacing_m")
        return self


class AccelerationMap(_Sampled):
    channels: list[str] = Field(min_length=1, description="one channel per column")
    units: Literal["m/s^2", "mm/s^2", "g"] = "m/s^2"


class TracksideMap(AccelerationMap):
    sleeper_indices: list[int] = Field(min_length=1, description="sleeper of each column")

    @field_validator("sleeper_indices")
    @classmethod
    def _indices(cls, value: list[int]) -> list[int]:
        if min(value) < 0:
            raise ValueError("sleeper indices must be >= 0")
        return value


class EncoderMap(_Sampled):
    angle: str = Field(description="beam angle channel, unwrapped")
    units: Literal["rad", "deg", "rev"] = "rad"
    radius_m: float = Field(gt=0, description="contact point moves radius_m x angle")
    laser_offset_m: float = Field(0.0, description="Delta x: spot ahead of the contact [m]")
    first_sleeper_centre_m: float = Field(0.0, description="position of sleeper 0 [m]")


class CsvOptions(_Strict):
    delimiter: str = Field(",", min_length=1, max_length=1)
    skip_rows: int = Field(0, ge=0, description="lines to skip before the header")
    comment: str | None = Field(None, min_length=1, max_length=1)


class ImportMapping(_Strict):
    """Which source channels become which canonical fields (see recording-format.md)."""

    format: str | None = Field(
        None, description="source format, a registered reader's name (railldv.io.formats(): "
        "csv, hdf5, mat, tdms and any plugin); default from the file extension"
    )
    recording_id: str | None = Field(None, min_length=1, description="default: file stem")
    csv: CsvOptions = CsvOptions()
    ldv: LdvMap
    camera: CameraMap | None = Field(None, description="none: camera-free (sleepers found "
                                     "in the LDV signal when processed)")
    track: TrackMap
    body_acceleration: AccelerationMap | None = None
    trackside: TracksideMap | None = None
    encoder: EncoderMap | None = None
    metadata: dict[str, str | int | float | bool] = Field(default_factory=dict)

    @field_validator("format")
    @classmethod
    def _format(cls, value: str | None) -> str | None:
        known = formats() if value is not None else []
        if value is not None and value not in known:
            raise ValueError(f"unknown source format {value!r}; registered formats: "
                             f"{', '.join(known)} (others come as railldv.readers plugins)")
        return value

    @model_validator(mode="after")
    def _lab(self) -> ImportMapping:
        camera = self.camera
        if camera is not None and camera.from_encoder and self.encoder is None:
            raise ValueError("camera.from_encoder = true needs an [encoder] section")
        if camera is not None and not camera.from_encoder and self.ldv.reference_times is None:
            raise ValueError("ldv.reference_times is required with a [camera] (the reference "
                             "objects in the LDV clock); leave [camera] out for camera-free")
        return self


def parse_mapping(data: dict, source: str = "mapping") -> ImportMapping:
    """Validate a mapping given as a dict (e.g. parsed TOML)."""
    try:
        return ImportMapping.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, f"{source}: invalid import mapping",
                                                  root="(mapping)",
                                                  see="docs/recording-format.md")) from None


def load_mapping(path: str | Path) -> ImportMapping:
    """Read and validate a mapping TOML file.

    Raises
    ------
    ConfigError
        Missing file, invalid TOML, unknown key or bad value (named).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such mapping file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    return parse_mapping(data, str(path))
