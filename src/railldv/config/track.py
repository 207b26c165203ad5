"""The vehicle, rail, track (with its defects) and irregularity sections."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from railldv.config.base import GRAVITY_M_S2, _Section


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


