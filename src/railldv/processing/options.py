"""Options of the recording processing pipeline (``railldv process``).

The physics and separation parameters live in :class:`~railldv.config.RailLdvConfig`
(``separation`` section: P%, ARIMA orders, f_L, f_H). How a recording is cut,
weighted and corrected is set here, in :class:`ProcessOptions`, validated like
the configuration (``extra="forbid"``, bounds, units in the names). On the
command line these are ``--set process.<key>=<value>`` and ``--weighting``.

The options that change results, together with the resolved configuration,
form the *run key* (:func:`run_config_toml`): a recording already stored with
the same run key (and the same file) is skipped by ``railldv process`` unless
``--force``. ``block_sleepers`` only changes how the work is split, never a
result, so it is not part of the key.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from railldv.config import RailLdvConfig
from railldv.errors import ConfigError, format_validation_error
from railldv.results.schema import LOW_SNR_DB, MAX_VIBRATION_SE

Weighting = Literal["adaptive", "paper", "centre"]
#: Names of railldv 0.1 that still work.
_WEIGHTING_ALIASES = {"gaussian": "paper"}


class ProcessOptions(BaseModel):
    """How ``railldv process`` cuts, weights and corrects a recording."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    weighting: Weighting = Field(
        "adaptive",
        description="adaptive: Gaussian offset weights whose width follows each sleeper "
        "centre's measured position uncertainty (clock fit, camera jitter, speed); paper: the "
        "fixed Gaussian of Section 5.3 (Fig. 12; 'gaussian' is an old name of it); centre: "
        "one segment of d / v at the estimated centre (Section 4)",
    )
    n_offsets: int = Field(
        9, ge=1, le=99, description="offset segments per sleeper, at most (odd) [-]"
    )
    neighbour_ratio: float = Field(
        0.01, gt=0, lt=1,
        description="paper weighting: Gaussian weight function at the neighbouring sleeper "
        "centres / its peak; also sets the adaptive width's upper limit [-]",
    )
    uncertainty_factor: float = Field(
        1.0, gt=0, le=10,
        description="adaptive weighting: weight width / position uncertainty of the centre [-]",
    )
    min_relative_weight: float = Field(
        0.01, ge=0, lt=1,
        description="adaptive weighting: offset segments whose weight is below this fraction "
        "of the centre's are not cut (fewer separations) [-]",
    )
    window_margin_factor: float = Field(
        0.0, ge=0, le=10,
        description="adaptive weighting: each segment is shortened at both ends by this "
        "times the centre's position uncertainty, to stay on the sleeper (0: the whole "
        "d / v; at most d / 4 a side) [-]",
    )
    body_correction: Literal["auto", "on", "off"] = Field(
        "auto",
        description="subtract the integrated /ldv/body_acceleration from the LDV velocity "
        "before separation; auto: when the channel exists",
    )
    body_highpass_hz: float | None = Field(
        None, gt=0,
        description="high-pass of the body-velocity integration [Hz]; default f_L / 4 "
        "(5 Hz if f_L = 0)",
    )
    trackside_highpass_hz: float | None = Field(
        None, gt=0,
        description="high-pass of the trackside-velocity integration [Hz]; default as body",
    )
    spectrum_points: int = Field(
        121, ge=16, le=4096,
        description="points of each sleeper's spectrum strip over [0, 2 f_H] (Fig. 9c-d) [-]",
    )
    speed_bin_kmh: float = Field(
        2.0, gt=0, description="width of the speed bins of the box plots (Fig. 11b-c) [km/h]"
    )
    low_snr_db: float = Field(
        LOW_SNR_DB, ge=-200, le=200,
        description="LOW_SNR flag below this combined SNR [dB]; the default, -20 dB (speckle "
        "RMS over ten times the vibration's), separates sleepers whose vibration RMS is "
        "likely off with the paper's separation; with the robust one it does not "
        "(docs/results-store.md)",
    )
    max_vibration_se: float = Field(
        MAX_VIBRATION_SE, gt=0, le=10,
        description="UNCERTAIN_VIBRATION flag from this relative standard error of the "
        "separated vibration's mean square (batch means over sub-segments) [-]; the default, "
        "0.5, is where one standard error below the estimate is 3 dB below it",
    )
    sleeper_source: Literal["auto", "camera", "ldv"] = Field(
        "auto",
        description="sleeper centres from the camera (through the clock fit) or found in the "
        "LDV signal itself (ldv: camera-free); auto: the camera when the recording has one",
    )
    passage_check: bool = Field(
        True,
        description="with a camera: also find the sleepers in the LDV signal and report how "
        "they agree with the camera's",
    )
    fuse_passages: bool = Field(
        True,
        description="adaptive weighting with a camera and passage_check: combine each camera "
        "centre with the sleeper passage found in the LDV signal by inverse variance, so the "
        "centres, speeds and weight widths follow the fused uncertainty",
    )
    block_sleepers: int = Field(
        64, ge=1, le=100_000,
        description="sleepers per parallel task (work split only; results do not depend on it)",
    )

    @field_validator("weighting", mode="before")
    @classmethod
    def _alias(cls, value: Any) -> Any:
        return _WEIGHTING_ALIASES.get(value, value) if isinstance(value, str) else value

    def integration_highpass_hz(self, f_low_hz: float, *, trackside: bool = False) -> float:
        """High-pass cut-off of an acceleration-to-velocity integration [Hz]."""
        if trackside and self.trackside_highpass_hz is not None:
            return self.trackside_highpass_hz
        if self.body_highpass_hz is not None:
            return self.body_highpass_hz
        return f_low_hz / 4.0 if f_low_hz > 0 else 5.0

    @property
    def offsets(self) -> int:
        """Segments per sleeper actually cut (1 for centre weighting)."""
        return 1 if self.weighting == "centre" else self.n_offsets


def resolve_options(options: ProcessOptions | dict[str, Any] | None = None,
                    **changes: Any) -> ProcessOptions:
    """ProcessOptions from None, a ProcessOptions or a dict, with ``changes`` applied."""
    if isinstance(options, ProcessOptions):
        data = options.model_dump()
    else:
        data = dict(options or {})
    data.update({k: v for k, v in changes.items() if v is not None})
    try:
        out = ProcessOptions(**data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, "invalid processing options",
                                                  prefix="process.")) from None
    if out.weighting != "centre" and out.n_offsets % 2 != 1:
        raise ConfigError(f"process.n_offsets must be odd, got {out.n_offsets}")
    return out


def split_overrides(overrides: dict[str, Any] | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split ``--set`` overrides into (configuration, ``process.*`` options)."""
    config: dict[str, Any] = {}
    process: dict[str, Any] = {}
    for key, value in (overrides or {}).items():
        if key.startswith("process."):
            process[key.removeprefix("process.")] = value
        else:
            config[key] = value
    return config, process


def options_toml(options: ProcessOptions) -> str:
    """The ``[process]`` table of the options that change results."""
    from railldv.tomlio import dumps

    data = options.model_dump(exclude={"block_sleepers"}, exclude_none=True)
    return dumps({"process": data})


def run_config_toml(config: RailLdvConfig, options: ProcessOptions) -> str:
    """The run key: resolved configuration followed by the ``[process]`` table.

    Stored as ``config_toml`` in the results database; ``load_config`` reads the
    configuration part (:func:`config_part`).
    """
    return config.to_toml() + "\n" + options_toml(options)


def config_part(run_toml: str) -> str:
    """The configuration TOML of a run key (everything before the ``[process]`` table)."""
    head, _, _ = run_toml.partition("\n[process]\n")
    return head.rstrip("\n") + "\n"
