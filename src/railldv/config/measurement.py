"""The LDV, simulation, speckle and separation sections."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, model_validator

from railldv.config.base import _Section
from railldv.errors import InvalidParameterError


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
        "robust", description="robust: Steps 1-2, then a spike-mixture state-space "
        "smoother and a median of three (of five at high speed with sparse spikes; "
        "docs/separation.md); paper: Steps 1-3 of Section 3.1 exactly"
    )
    robust_threshold: float = Field(
        3.0, gt=0, le=100,
        description="c, the robust smoother's first outlier share: residuals beyond c "
        "scaled MADs [scaled MADs]",
    )
    robust_iterations: int = Field(
        3, ge=0, le=100, description="EM passes of the robust method's spike-mixture "
        "smoother (0: the paper's result) [-]"
    )
    robust_min_kurtosis: float = Field(
        6.0, ge=-2, description="the robust method refines only residuals of higher excess "
        "kurtosis (Gaussian: 0) [-]"
    )
    robust_floor_subtraction: float = Field(
        0.0, ge=0, le=1, description="alpha, the robust method's optional in-band "
        "noise-floor subtraction: gain max(0, 1 - alpha N / S(f)) in [f_L, f_H), N the "
        "periodogram level of x1 over (f_H, 2 f_H); 0 (the default) turns it off; 0.5 "
        "measured in docs/separation.md [-]"
    )
    robust_wiener_passes: int = Field(
        6, ge=0, le=20, description="passes of the robust method's last stage, an "
        "empirical Wiener filter of x1 in [f_L, f_H) with a running median of x0 as the "
        "pilot, its window adapted again each pass (it stops when the window repeats); "
        "0 turns it off; the default 6 is measured in docs/separation.md [-]"
    )

    @model_validator(mode="after")
    def _band(self) -> SeparationParams:
        if self.f_low_hz >= self.f_high_hz:
            raise ValueError(
                f"separation.f_low_hz ({self.f_low_hz}) must be below "
                f"separation.f_high_hz ({self.f_high_hz})"
            )
        return self


