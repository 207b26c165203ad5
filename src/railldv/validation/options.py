"""Options of validation and calibration (``--set validation.<key>=<value>`` on the CLI)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from railldv.config import RailLdvConfig
from railldv.errors import ConfigError, format_validation_error


class ValidationOptions(BaseModel):
    """How measured and simulated signals are cut and compared."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    band_hz: tuple[float, float] | None = Field(
        None, description="band of the sleeper-vibration spectra [Hz]; default "
        "[f_L, f_H] of the separation (20 Hz if f_L = 0)")
    bands_per_octave: int = Field(3, ge=1, le=24, description="log bands per octave [-]")
    noise_band_hz: tuple[float, float] = Field(
        (0.0, 10e3), description="band of the noise mean spectra (Fig. 5c-d: 0-10 kHz) [Hz]")
    speed_bin_kmh: float = Field(
        1.0, gt=0, description="passes and sleepers whose speeds round to the same multiple "
        "of this are one speed [km/h]")
    simulated_sleeper: int | None = Field(
        None, ge=0, description="simulated sleeper compared with every trackside sleeper; "
        "default the centre one (Fig. 5a-b), away from the rail ends")
    half_width_spacings: float = Field(
        1.5, gt=0, le=10, description="wheel-position window around the sleeper, in sleeper "
        "spacings (Section 5.1: 1.5) [-]")
    highpass_hz: float | None = Field(
        None, gt=0, description="high-pass of the trackside integration, applied to the "
        "simulated velocity too [Hz]; default f_L / 4 (5 Hz if f_L = 0)")
    max_noise_segments: int = Field(
        40, ge=1, le=10_000, description="sleeper segments per speed used for the noise "
        "comparison (evenly spread) [-]")
    seed: int = Field(0, ge=0, description="seed of the simulations (irregularity, speckle)")

    def resolved_band_hz(self, config: RailLdvConfig) -> tuple[float, float]:
        if self.band_hz is not None:
            return self.band_hz
        sep = config.separation
        return (sep.f_low_hz if sep.f_low_hz > 0 else 20.0, sep.f_high_hz)

    def resolved_highpass_hz(self, config: RailLdvConfig) -> float:
        if self.highpass_hz is not None:
            return self.highpass_hz
        f_low = config.separation.f_low_hz
        return f_low / 4.0 if f_low > 0 else 5.0


def resolve_validation_options(options: ValidationOptions | dict[str, Any] | None
                               ) -> ValidationOptions:
    """Options from an object, a dict of fields or None (defaults); bad keys -> ConfigError."""
    if isinstance(options, ValidationOptions):
        return options
    try:
        return ValidationOptions.model_validate(dict(options or {}))
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, "invalid validation options",
                                                  prefix="validation.")) from None


def split_validation_overrides(overrides: dict[str, Any] | None
                               ) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split ``--set`` overrides into config keys and ``validation.*`` option keys."""
    config, options = {}, {}
    for key, value in (overrides or {}).items():
        if key.startswith("validation."):
            options[key.removeprefix("validation.")] = value
        else:
            config[key] = value
    return config, options
