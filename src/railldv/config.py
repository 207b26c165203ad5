"""Parameter models (pydantic) and configuration loading.

A configuration is a :class:`RailLdvConfig`: one section per physical
sub-system, every field in SI units with the paper's symbol in its description.
Presets are TOML files embedded in the package (``railldv/presets``);
``vtrack`` is Table A1 and Table B1 of Zeng, Núñez & Li (2024) exactly.

A user TOML file names ``preset = "..."`` and overrides only the keys it lists::

    preset = "vtrack"
    [track]
    support_scatter = 0.0
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from railldv.errors import ConfigError, InvalidParameterError, format_validation_error

GRAVITY_M_S2 = 9.81


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


class VehicleParams(_Section):
    """Quarter vehicle (Eqs. 1-2)."""

    mass_kg: float = Field(50.0, gt=0, description="m_v, vehicle (sprung) mass [kg]")
    suspension_stiffness_n_per_m: float = Field(
        230e3, gt=0, description="k_v, suspension stiffness [N/m]"
    )
    suspension_damping_n_s_per_m: float = Field(
        100.0, ge=0, description="c_v, suspension damping [N s/m]"
    )
    wheel_mass_kg: float = Field(40.0, gt=0, description="m_w, wheel mass incl. axle box [kg]")
    wheel_radius_m: float = Field(0.065, gt=0, description="r_w, wheel radius [m]")
    static_preload_n: float = Field(
        0.0, ge=0, description="extra static load on the vehicle mass, downward [N]"
    )

    @property
    def static_load_n(self) -> float:
        """Total static wheel load W = (m_v + m_w) g + preload [N]."""
        return (self.mass_kg + self.wheel_mass_kg) * GRAVITY_M_S2 + self.static_preload_n

    @property
    def hertz_coefficient(self) -> float:
        """G = 4.57 r_w^-0.149 x 1e-8 [m/N^(2/3)] (Eq. 5)."""
        return 4.57 * self.wheel_radius_m**-0.149 * 1e-8


class RailParams(_Section):
    """Simply supported rail (Eq. 4, Appendix A): Euler-Bernoulli, or Timoshenko."""

    mass_per_length_kg_per_m: float = Field(
        3.51, gt=0, description="m_r, rail mass per unit length [kg/m]"
    )
    second_moment_of_area_m4: float = Field(
        50803e-12, gt=0, description="I, second moment of area [m^4]"
    )
    elastic_modulus_pa: float = Field(205.1e9, gt=0, description="E, elastic modulus [Pa]")
    n_modes: Annotated[int, Field(ge=1, le=2000)] | Literal["auto"] = Field(
        25, description='n_m, number of Ritz sine modes, or "auto": the modes that resolve '
        "the band up to the separation's f_H and the pinned-pinned frequency [-]")

    beam_theory: Literal["euler-bernoulli", "timoshenko"] = Field(
        "euler-bernoulli", description="euler-bernoulli: the paper's rail (Eq. 4); "
        "timoshenko: with shear deformation and rotary inertia (operational rails)")
    shear_modulus_pa: float = Field(
        81e9, gt=0, description="G, shear modulus of the rail steel (timoshenko only) [Pa]")
    shear_coefficient: float = Field(
        0.4, gt=0, le=1, description="kappa, shear coefficient of the rail section for "
        "vertical bending (timoshenko only; ~0.4 for Vignole rails) [-]")
    density_kg_per_m3: float = Field(
        7850.0, gt=0, description="rho, rail steel density; with m_r it gives the section "
        "area A = m_r / rho and the rotary inertia rho I (timoshenko only) [kg/m^3]")

    @property
    def bending_stiffness_n_m2(self) -> float:
        """EI [N m^2]."""
        return self.elastic_modulus_pa * self.second_moment_of_area_m4

    @property
    def shear_stiffness_n(self) -> float:
        """kappa G A with A = m_r / rho [N]."""
        area = self.mass_per_length_kg_per_m / self.density_kg_per_m3
        return self.shear_coefficient * self.shear_modulus_pa * area

    @property
    def rotary_inertia_kg_m(self) -> float:
        """rho I, rotary inertia per unit length [kg m]."""
        return self.density_kg_per_m3 * self.second_moment_of_area_m4


#: Defect kinds of :class:`TrackDefect` and the factors each applies by default:
#: (rail-pad stiffness, rail-pad damping, ballast stiffness, ballast damping).
DEFECT_KINDS = ("void", "soft_pad", "missing_pad", "stiff_pad", "degraded_ballast")
DEFECT_DEFAULT_FACTORS: dict[str, tuple[float, float]] = {
    # a soft (crushed, aged) rail pad: a quarter of the stiffness, the damping kept
    "soft_pad": (0.25, 1.0),
    # no pad: the rail only touches the sleeper through the loose fastening
    "missing_pad": (0.02, 0.05),
    # a worn, hardened pad: stiffer and less damped
    "stiff_pad": (4.0, 0.5),
    # fouled or loosened ballast: lower k_s, higher c_s
    "degraded_ballast": (0.3, 2.0),
}


class TrackDefect(_Section):
    """One sleeper's support defect (``[[track.defects]]``), overriding its k_r, c_r, k_s, c_s.

    ``void``: a hanging sleeper, a unilateral ballast support that carries load only once
    the sleeper has moved down by ``gap_m`` (the void), then with k_s, c_s.
    ``soft_pad``, ``missing_pad``, ``stiff_pad``: the rail pad's k_r and c_r multiplied
    by ``stiffness_factor`` and ``damping_factor``; ``degraded_ballast``: k_s and c_s
    multiplied. The factors default per kind (:data:`DEFECT_DEFAULT_FACTORS`).
    """

    sleeper: int = Field(ge=0, description="0-based index of the sleeper [-]")
    kind: Literal["void", "soft_pad", "missing_pad", "stiff_pad", "degraded_ballast"] = Field(
        description="the defect: void, soft_pad, missing_pad, stiff_pad, degraded_ballast")
    gap_m: float | None = Field(
        None, ge=0, le=0.05, description="void only: gap under the sleeper before the ballast "
        "carries it [m]")
    stiffness_factor: float | None = Field(
        None, gt=0, le=100, description="pad or ballast kinds: stiffness multiplier [-]")
    damping_factor: float | None = Field(
        None, ge=0, le=100, description="pad or ballast kinds: damping multiplier [-]")

    @model_validator(mode="after")
    def _fields_of_kind(self) -> TrackDefect:
        if self.kind == "void":
            if self.gap_m is None:
                raise ValueError(f"a void at sleeper {self.sleeper} needs gap_m, the gap "
                                 "under the sleeper in m (e.g. gap_m = 0.5e-3)")
            if self.stiffness_factor is not None or self.damping_factor is not None:
                raise ValueError(f"a void at sleeper {self.sleeper} takes gap_m only, not "
                                 "stiffness_factor or damping_factor")
        elif self.gap_m is not None:
            raise ValueError(f"gap_m is for kind = \"void\" only; sleeper {self.sleeper} has "
                             f"kind = {self.kind!r} (use stiffness_factor, damping_factor)")
        return self

    @property
    def factors(self) -> tuple[float, float]:
        """(stiffness, damping) multipliers applied (1, 1 for a void) [-]."""
        if self.kind == "void":
            return 1.0, 1.0
        k, c = DEFECT_DEFAULT_FACTORS[self.kind]
        return (k if self.stiffness_factor is None else self.stiffness_factor,
                c if self.damping_factor is None else self.damping_factor)

    @property
    def on_pad(self) -> bool:
        """True if the defect changes the rail pad, False if the ballast."""
        return self.kind in ("soft_pad", "missing_pad", "stiff_pad")


class TrackParams(_Section):
    """Discrete supports: rail pads, rigid sleepers, sleeper pads (Eq. 3)."""

    n_sleepers: int = Field(25, ge=1, le=10_000, description="n_s, number of sleepers [-]")
    sleeper_mass_kg: float = Field(1.15, gt=0, description="m_s, sleeper mass [kg]")
    sleeper_width_m: float = Field(0.04, gt=0, description="d, sleeper width [m]")
    sleeper_spacing_m: float = Field(0.1258, gt=0, description="d_s, sleeper spacing [m]")
    rail_pad_stiffness_n_per_m: float = Field(
        200e6, gt=0, description="k_r, rail pad stiffness [N/m]"
    )
    rail_pad_damping_n_s_per_m: float = Field(
        1.9e3, ge=0, description="c_r, rail pad damping [N s/m]"
    )
    sleeper_pad_stiffness_n_per_m: float = Field(
        10e6, gt=0, description="k_s, sleeper pad / ballast stiffness [N/m]"
    )
    sleeper_pad_damping_n_s_per_m: float = Field(
        860.0, ge=0, description="c_s, sleeper pad / ballast damping [N s/m]"
    )
    support_scatter: float = Field(
        0.05,
        ge=0,
        le=0.3,
        description="relative standard deviation of k_r, c_r, k_s, c_s per sleeper "
        "(Section 5.1 uses 0.05; 0 gives the nominal track) [-]",
    )
    defects: tuple[TrackDefect, ...] = Field(
        (), description="per-sleeper support defects ([[track.defects]]), applied after the "
        "scatter")

    absorbing_end_sleepers: int = Field(
        0, ge=0, description="N_a, sleepers at each rail end whose pad damping (c_r, c_s) "
        "rises quadratically towards the end, absorbing the waves the pinned ends would "
        "reflect (0: the paper's finite rail) [-]")
    absorbing_damping_factor: float = Field(
        10.0, ge=0, description="extra damping of the outermost absorbing sleeper, in "
        "multiples of its own c_r and c_s [-]")

    @model_validator(mode="after")
    def _absorbing_fits(self) -> TrackParams:
        if 2 * self.absorbing_end_sleepers >= self.n_sleepers:
            raise ValueError(
                f"track.absorbing_end_sleepers ({self.absorbing_end_sleepers}) at each end "
                f"must leave sleepers between them (n_sleepers = {self.n_sleepers})")
        return self

    @model_validator(mode="after")
    def _width_fits(self) -> TrackParams:
        if self.sleeper_width_m >= self.sleeper_spacing_m:
            raise ValueError(
                f"track.sleeper_width_m ({self.sleeper_width_m}) must be smaller than "
                f"track.sleeper_spacing_m ({self.sleeper_spacing_m})"
            )
        seen: set[int] = set()
        for defect in self.defects:
            if defect.sleeper >= self.n_sleepers:
                raise ValueError(
                    f"track.defects: sleeper {defect.sleeper} is outside 0..{self.n_sleepers - 1}"
                    f" (track.n_sleepers = {self.n_sleepers})")
            if defect.sleeper in seen:
                raise ValueError(f"track.defects: sleeper {defect.sleeper} has two defects; "
                                 "give one entry per sleeper")
            seen.add(defect.sleeper)
        return self

    @property
    def rail_length_m(self) -> float:
        """l = n_s d_s [m] (Appendix A)."""
        return self.n_sleepers * self.sleeper_spacing_m


class IrregularityParams(_Section):
    """Vertical rail irregularity: white noise through a low-pass Butterworth (Section 2.3)."""

    enabled: bool = Field(True, description="false gives a smooth rail")
    noise_power_dbw: float = Field(
        -120.0,
        le=0,
        description="P_r, power of the white noise per grid sample, 10 log10(variance/1 m^2) "
        "[dBW]",
    )
    passband_wavelength_m: float = Field(
        0.010, gt=0, description="lambda_pass, passband edge wavelength [m]"
    )
    stopband_wavelength_m: float = Field(
        0.0004, gt=0, description="lambda_stop, stopband edge wavelength [m]"
    )
    stopband_attenuation_db: float = Field(55.0, gt=0, description="h_stop [dB]")
    passband_ripple_db: float = Field(
        1.0, gt=0, lt=3.01, description="allowed loss at lambda_pass [dB]"
    )
    grid_spacing_m: float = Field(
        5e-5,
        gt=0,
        description="spacing of the fixed spatial grid the profile is generated on; sets "
        "resolution only, not the spectrum [m]",
    )
    noise_reference_spacing_m: float | None = Field(
        None,
        gt=0,
        description="sample spacing at which the white noise has power P_r; with P_r it sets "
        "the irregularity level (PSD 2 10^(P_r/10) spacing |H|^2). Not given in the paper; "
        "default lambda_stop / 2, the coarsest grid that resolves the stopband [m]",
    )

    @property
    def reference_spacing_m(self) -> float:
        """Resolved spacing at which the white noise has power P_r [m]."""
        if self.noise_reference_spacing_m is not None:
            return self.noise_reference_spacing_m
        return self.stopband_wavelength_m / 2

    @model_validator(mode="after")
    def _wavelengths(self) -> IrregularityParams:
        if self.stopband_wavelength_m >= self.passband_wavelength_m:
            raise ValueError(
                "irregularity.stopband_wavelength_m must be shorter than "
                "irregularity.passband_wavelength_m (low-pass in wavenumber)"
            )
        if self.grid_spacing_m >= self.stopband_wavelength_m / 2:
            raise ValueError(
                f"irregularity.grid_spacing_m ({self.grid_spacing_m}) must be below half of "
                f"irregularity.stopband_wavelength_m ({self.stopband_wavelength_m}) to resolve it"
            )
        return self


class LdvParams(_Section):
    """Train-borne LDV geometry and acquisition (Eq. 6)."""

    laser_wheel_offset_m: float = Field(
        0.063, description="Delta x, laser spot position ahead of the contact point [m]"
    )
    sampling_rate_hz: float = Field(
        100e3, gt=0, description="sampling rate of the LDV velocity signal [Hz]"
    )


class SimulationParams(_Section):
    """Time integration (Newmark-beta) and run extent."""

    time_step_s: float = Field(1e-5, gt=0, le=1e-3, description="Delta t, time step [s]")
    newmark_gamma: float = Field(0.5, ge=0.5, le=1.0, description="gamma [-]")
    newmark_beta: float = Field(0.25, ge=0.25, le=0.5, description="beta [-]")
    x_start_m: Annotated[float, Field(ge=0)] | Literal["auto"] = Field(
        0.0, description='x_0, initial contact position [m]; "auto": the end-effect decay '
        "length ln(100)/beta from the rail end, so the pass starts clean (no entry transient)")
    x_end_m: float | None = Field(
        None, gt=0, description="final contact position [m]; default the rail length"
    )


class SpeckleParams(_Section):
    """Speckle-translation model (Section 2.1, Appendix B, Table B1)."""

    wavelength_m: float = Field(1550e-9, gt=0, description="lambda, laser wavelength [m]")
    spot_diameter_m: float = Field(0.19e-3, gt=0, description="w, laser spot diameter [m]")
    detector_speckles: float = Field(
        2.0, gt=0, le=64, description="A, speckles covered by the photodetector length [-]"
    )
    distance_m: float = Field(2.7, gt=0, description="R, target-photodetector distance [m]")
    grid_along: int = Field(200, ge=1, le=10_000, description="m, grids along translation [-]")
    grid_across: int = Field(100, ge=1, le=10_000, description="n, grids across [-]")
    cutoff_hz: float = Field(100e3, gt=0, description="f_C, front-end low-pass cut-off [Hz]")
    acquisition: Literal["sampled", "anti-aliased"] = Field(
        "sampled",
        description="sampled: the f_C-filtered noise sampled at fs, content above fs/2 "
        "folds in (a DAQ without its own anti-alias filter; the paper's f_C = fs); "
        "anti-aliased: also band-limited to 0.4-0.5 fs before sampling",
    )
    reference_phase_rad: float = Field(0.0, description="theta_R, reference beam phase [rad]")
    mean_intensity: float = Field(1.0, gt=0, description="<I_S>, mean speckle intensity [-]")

    @property
    def speckle_size_m(self) -> float:
        """l_C = lambda R / (pi w) (Eq. B.6) [m]."""
        return self.wavelength_m * self.distance_m / (math.pi * self.spot_diameter_m)

    def correlation_time_s(self, speed_m_s: float) -> float:
        """tau_C = (1/|v|) (1/w^2 + 1/l_C^2)^(-1/2) (Eq. B.9) [s]."""
        if not speed_m_s > 0:
            raise InvalidParameterError(f"speed must be > 0 m/s, got {speed_m_s}")
        w, lc = self.spot_diameter_m, self.speckle_size_m
        return (1.0 / w**2 + 1.0 / lc**2) ** -0.5 / speed_m_s


class SeparationParams(_Section):
    """Vibration-noise separation (Section 3.1); defaults from Section 3.2."""

    spike_percent: float = Field(
        25.0, ge=0, lt=100, description="P%, share of samples labelled as large spikes [%]"
    )
    ar_order: int = Field(20, ge=0, le=200, description="p_A, ARIMA autoregressive order [-]")
    diff_order: int = Field(1, ge=0, le=2, description="d_A, ARIMA differencing order [-]")
    ma_order: int = Field(1, ge=0, le=10, description="q_A, ARIMA moving-average order [-]")
    f_low_hz: float = Field(
        0.0, ge=0, description="f_L, band-pass low cut-off (0 gives a low-pass) [Hz]"
    )
    f_high_hz: float = Field(2000.0, gt=0, description="f_H, band-pass high cut-off [Hz]")
    filter_order: int = Field(
        4, ge=1, le=12, description="Butterworth order of each zero-phase filter [-]"
    )
    arima_backend: Literal["numba", "statsmodels"] = Field(
        "numba", description="numba: fast conditional fit; statsmodels: exact MLE"
    )
    method: Literal["robust", "paper"] = Field(
        "robust", description="robust: Steps 1-2, then band-limited residual despiking "
        "(docs/separation.md); paper: Steps 1-3 of Section 3.1 exactly"
    )
    robust_threshold: float = Field(
        3.0, gt=0, le=100,
        description="c, residual rejection threshold of the robust method [scaled MADs]",
    )
    robust_iterations: int = Field(
        8, ge=0, le=100, description="rejection passes of the robust method [-]"
    )
    robust_min_kurtosis: float = Field(
        6.0, ge=-2, description="the robust method refines only residuals of higher excess "
        "kurtosis (Gaussian: 0) [-]"
    )

    @model_validator(mode="after")
    def _band(self) -> SeparationParams:
        if self.f_low_hz >= self.f_high_hz:
            raise ValueError(
                f"separation.f_low_hz ({self.f_low_hz}) must be below "
                f"separation.f_high_hz ({self.f_high_hz})"
            )
        return self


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
