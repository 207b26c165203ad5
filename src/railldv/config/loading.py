"""The whole configuration, the embedded presets and loading from TOML and overrides."""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationError, model_validator

from railldv.config.base import _Section
from railldv.config.measurement import LdvParams, SeparationParams, SimulationParams, SpeckleParams
from railldv.config.track import IrregularityParams, RailParams, TrackParams, VehicleParams
from railldv.errors import ConfigError, format_validation_error


class RailLdvConfig(_Section):
    """The whole configuration: one section per sub-system."""

    preset: str | None = Field(None, description="preset this configuration started from")
    vehicle: VehicleParams = VehicleParams()
    rail: RailParams = RailParams()
    track: TrackParams = TrackParams()
    irregularity: IrregularityParams = IrregularityParams()
    ldv: LdvParams = LdvParams()
    simulation: SimulationParams = SimulationParams()
    speckle: SpeckleParams = SpeckleParams()
    separation: SeparationParams = SeparationParams()

    @model_validator(mode="after")
    def _run_extent(self) -> RailLdvConfig:
        length = self.track.rail_length_m
        sim = self.simulation
        x_end = length if sim.x_end_m is None else sim.x_end_m
        x_start = self.x_start_m
        shown = (f"{x_start:.6g}" if sim.x_start_m == "auto" else f"{x_start}") + (
            " (auto)" if sim.x_start_m == "auto" else "")
        if x_start >= length:
            raise ValueError(
                f"simulation.x_start_m ({shown}) must lie on the rail (length {length} m)"
            )
        if not x_start < x_end <= length:
            raise ValueError(
                f"simulation.x_end_m ({x_end}) must be above simulation.x_start_m "
                f"({shown}) and at most the rail length {length} m"
            )
        return self

    @property
    def end_decay_length_m(self) -> float:
        """ln(100) / beta: where a rail end's influence on the static deflection is 1 % [m].

        beta = (k_eq / (4 EI d_s))^(1/4) is the decay wavenumber of the rail on the smeared
        support, k_eq = k_r k_s / (k_r + k_s) the nominal pad and sleeper pad in series.
        """
        t = self.track
        k_eq = (t.rail_pad_stiffness_n_per_m * t.sleeper_pad_stiffness_n_per_m
                / (t.rail_pad_stiffness_n_per_m + t.sleeper_pad_stiffness_n_per_m))
        beta = (k_eq / (4.0 * self.rail.bending_stiffness_n_m2 * t.sleeper_spacing_m)) ** 0.25
        return math.log(100.0) / beta

    @property
    def x_start_m(self) -> float:
        """Resolved initial contact position x_0 [m] ("auto": :attr:`end_decay_length_m`)."""
        sim = self.simulation
        return self.end_decay_length_m if sim.x_start_m == "auto" else float(sim.x_start_m)

    @property
    def x_end_m(self) -> float:
        """Resolved final contact position [m]."""
        sim = self.simulation
        return self.track.rail_length_m if sim.x_end_m is None else sim.x_end_m

    def to_toml(self) -> str:
        """The resolved configuration as TOML (loadable by :func:`load_config`)."""
        from railldv.tomlio import dumps

        data = self.model_dump(exclude_none=True)
        if not data["track"]["defects"]:
            del data["track"]["defects"]  # a sound track reads as before defects existed
        return dumps(data)

    def with_overrides(self, overrides: dict[str, Any]) -> RailLdvConfig:
        """A copy with dotted-key overrides applied, e.g. ``{"track.support_scatter": 0}``."""
        data = self.model_dump(exclude_none=True)
        _merge(data, _dotted_to_nested(overrides))
        return _validate(data, source="overrides")


PRESETS = ("vtrack", "vtrack-lab", "ballasted")

#: The default preset of each kind of work, one for the API and the CLI alike.
SIMULATION_PRESET = "vtrack"
"""Simulations and studies (``simulate``, ``speckle``, ``study``, ``separate`` of a plain
signal, ``load_config()``): the V-Track rig of Tables A1 and B1."""
PROCESS_PRESET = "ballasted"
"""Field recordings (``process``, ``synth-recording``, ``separate`` of a field recording):
an operational ballasted track, band f_L-f_H = 80-300 Hz (Section 4)."""
LAB_PRESET = "vtrack-lab"
"""Laboratory (encoder) recordings (``validate``, ``calibrate``, ``separate`` of a lab
recording)."""


def preset_names() -> tuple[str, ...]:
    """Names of the embedded presets."""
    return PRESETS


def _read_preset(name: str) -> dict[str, Any]:
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; choose one of: {', '.join(PRESETS)}")
    text = resources.files("railldv.presets").joinpath(f"{name}.toml").read_text("utf-8")
    data = tomllib.loads(text)
    base = data.pop("preset", None)
    if base is not None and base != name:
        # A preset may itself derive from another (vtrack-lab from vtrack).
        parent = _read_preset(base)
        _merge(parent, data)
        data = parent
    data["preset"] = name
    return data


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> None:
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge(base[key], value)
        else:
            base[key] = value


def _dotted_to_nested(overrides: dict[str, Any]) -> dict[str, Any]:
    nested: dict[str, Any] = {}
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        if len(parts) != 2 or not all(parts):
            raise ConfigError(f"override key {dotted!r} must look like 'section.key'")
        nested.setdefault(parts[0], {})[parts[1]] = value
    return nested


def _validate(data: dict[str, Any], source: str) -> RailLdvConfig:
    try:
        return RailLdvConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(
            exc, f"invalid configuration from {source}", root="(config)",
            see="'railldv config show'")) from None


def load_config(
    source: str | Path | RailLdvConfig | None = SIMULATION_PRESET,
    overrides: dict[str, Any] | None = None,
) -> RailLdvConfig:
    """Load a configuration from a preset name, a TOML file or an existing config.

    Parameters
    ----------
    source
        A preset name (``"vtrack"``, ``"vtrack-lab"``, ``"ballasted"``), a path
        to a TOML file, a :class:`RailLdvConfig`, or None for ``"vtrack"``.
        A TOML file may name ``preset = "..."`` (default ``"vtrack"``) and
        overrides only the keys it lists.
    overrides
        Dotted keys applied last, e.g. ``{"irregularity.enabled": False}``.

    Raises
    ------
    ConfigError
        Unknown preset, unreadable file, unknown key or out-of-range value; the
        message names the key.
    """
    if isinstance(source, RailLdvConfig):
        config = source
    else:
        name = "vtrack" if source is None else str(source)
        if name in PRESETS:
            config = _validate(_read_preset(name), source=f"preset {name!r}")
        else:
            config = _validate(_read_toml_file(Path(name)), source=str(name))
    return config.with_overrides(overrides) if overrides else config


def _read_toml_file(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ConfigError(
            f"{path}: no such preset or file; presets are {', '.join(PRESETS)}, "
            "or give the path of a TOML file"
        )
    try:
        user = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    base_name = user.pop("preset", "vtrack")
    if not isinstance(base_name, str):
        raise ConfigError(f"{path}: preset must be a string naming one of {', '.join(PRESETS)}")
    data = _read_preset(base_name)
    _merge(data, user)
    return data


def parse_override(text: str) -> tuple[str, Any]:
    """Parse a CLI override ``section.key=value`` (value in TOML syntax, or a bare string)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"override {text!r} must look like section.key=value")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key.strip(), value
