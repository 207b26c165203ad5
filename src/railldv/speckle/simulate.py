"""Speckle-translation noise: Eqs. 8-10 on a moving photodetector, then the front end.

Pipeline at one speed (Section 2.1, Appendix B):

1. Geometry: l_C (Eq. B.6), tau_C (Eq. B.9), internal step tau_C / m.
2. Pattern: the speckle columns the detector and the filter run-in reach
   (:mod:`railldv.speckle.pattern`).
3. Field: the complex sum sqrt(I_S) exp(i (theta_R - theta_S)) over the detector,
   as a moving box sum (:func:`railldv.speckle.kernels.detector_field`); its phase is
   theta_M (Eq. 8) and its modulus |I_M| (Eq. B.5).
4. Eq. 10: Delta theta_M(j) = theta_M(j) - theta_M(j - 1) wrapped into
   [-pi/2, pi/2). Eq. 8 is an arctan, so theta_M is only defined modulo pi and the
   paper constrains |Delta theta_M| < pi/2; the wrap is the same whether theta_M is
   taken from arctan or from atan2 of the field. Then
   xi = lambda / (4 pi) * Delta theta_M / (tau_C / m) (Eq. 9).
5. Front end: the f_C low-pass and the sampling onto fs, by the configured
   acquisition model (:mod:`railldv.speckle.frontend`).

Time 0 is detector step 0 (detector over pattern columns 0 ... A - 1); output
sample k is at k / fs. xi(j) is the backward difference between steps j - 1 and
j, so it estimates d theta_M / dt at t_j - tau_C / (2 m); the filters and the
resampler use that time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from railldv.config import RailLdvConfig
from railldv.errors import InvalidParameterError
from railldv.speckle.frontend import (
    IDENTITY_TAPS,
    Resampler,
    acquisition_stages,
    apply_front_end,
    grid_taps,
)
from railldv.speckle.geometry import SpeckleGeometry, speckle_geometry
from railldv.speckle.kernels import detector_field, first_restart, phase_increments
from railldv.speckle.pattern import SpecklePattern, TaskKey, draw_pattern
from railldv.units import check_positive

# Internal steps per chunk of the non-diagnostic path: bounds memory on long runs.
CHUNK_STEPS = 1 << 20


@dataclass(frozen=True)
class _Plan:
    geometry: SpeckleGeometry
    taps: np.ndarray
    resample: Resampler
    wavelength_m: float
    reference_phase_rad: float


def _plan(config: RailLdvConfig, speed_kmh: float, fs_hz: float) -> _Plan:
    params = config.speckle
    geometry = speckle_geometry(params, speed_kmh)
    rate = geometry.internal_rate_hz
    taps, resample = acquisition_stages(params.acquisition, params.cutoff_hz, fs_hz, rate)
    return _Plan(
        geometry=geometry,
        taps=taps,
        resample=resample,
        wavelength_m=params.wavelength_m,
        reference_phase_rad=params.reference_phase_rad,
    )


def _step_range(plan: _Plan, t_first_s: float, t_last_s: float) -> tuple[int, int]:
    """Steps j_a ... j_b whose filtered xi the resampler needs for outputs in [t_first, t_last]."""
    dt = plan.geometry.step_s
    reach = plan.resample.half_width_s
    j_a = math.floor((t_first_s - reach) / dt + 0.5) - 1
    j_b = math.ceil((t_last_s + reach) / dt + 0.5) + 1
    return j_a, j_b


def _half(plan: _Plan) -> int:
    return (plan.taps.size - 1) // 2


def _column_range(plan: _Plan, j_a: int, j_b: int, half: int) -> tuple[int, int]:
    """Pattern columns the sliding sum touches for theta_M at steps j_a - H - 1 ... j_b + H."""
    g = plan.geometry
    first_cell = first_restart(j_a - half - 1)
    last_cell = j_b + half + g.detector_along_cells - 1
    return first_cell // g.grid_along, last_cell // g.grid_along


def _xi_scale(plan: _Plan) -> float:
    """Eqs. 9-10: xi = lambda / (4 pi) * Delta theta_M / (tau_C / m) [m/s per rad]."""
    return plan.wavelength_m / (4.0 * np.pi) / plan.geometry.step_s


def _raw_xi(
    plan: _Plan, sums: np.ndarray, pattern: SpecklePattern, j_a: int, j_b: int, half: int
) -> np.ndarray:
    """Unfiltered xi at steps j_a - H ... j_b + H (H = ``half``) [m/s]."""
    g = plan.geometry
    delta = phase_increments(
        sums, pattern.first_column, g.grid_along, g.detector_along_cells,
        j_a - half - 1, j_b - j_a + 2 * half + 2,
    )
    return _xi_scale(plan) * delta


#: Largest signal simulate_speckle returns (1.6 GB of float64, 2000 s at 100 kHz).
MAX_OUTPUT_SAMPLES = 200_000_000


def _check_run(duration_s: float, fs_hz: float) -> int:
    duration = check_positive("duration_s", duration_s)
    fs = check_positive("fs_hz", fs_hz)
    n_out = round(duration * fs)
    if n_out > MAX_OUTPUT_SAMPLES:
        raise InvalidParameterError(
            f"duration_s * fs_hz = {n_out} samples is more than {MAX_OUTPUT_SAMPLES} (the "
            "result is one array in memory); simulate shorter pieces with their own task keys"
        )
    if n_out < 1:
        raise InvalidParameterError(
            f"duration_s ({duration_s}) is shorter than one sample at fs_hz={fs_hz}"
        )
    return n_out


def _pattern_for(plan, config, j_a, j_b, half, seed, task
                 ) -> tuple[SpecklePattern, np.ndarray]:
    first, last = _column_range(plan, j_a, j_b, half)
    pattern = draw_pattern(config.speckle, plan.geometry, first, last, seed=seed, task=task)
    sums = pattern.column_sums(plan.geometry.detector_across_cells, plan.reference_phase_rad)
    return pattern, sums


def simulate_speckle(
    config: RailLdvConfig,
    speed_kmh: float,
    duration_s: float,
    *,
    fs_hz: float | None = None,
    seed: int = 0,
    task: TaskKey = 0,
    progress: Callable[[int, int], None] | None = None,
) -> np.ndarray:
    """Simulated speckle noise xi(t) of a train-borne LDV at fs (Section 2.1) [m/s].

    Parameters
    ----------
    config
        Configuration; uses ``config.speckle`` (Table B1) and, by default,
        ``config.ldv.sampling_rate_hz``.
    speed_kmh
        Vehicle speed v [km/h]; tau_C is proportional to 1 / v (Eq. B.9).
    duration_s
        Signal length; exactly ``round(duration_s * fs_hz)`` samples at t = k / fs.
    fs_hz
        Output sampling rate [Hz] (default ``config.ldv.sampling_rate_hz``).
    seed, task
        Random streams ``generator(seed, "speckle", task, ...)``: the same (seed, task)
        is the same speckle surface at every speed and duration.
    progress
        Called as ``progress(samples_done, samples_total)`` after each chunk.

    Raises
    ------
    InvalidParameterError
        Non-finite or non-positive speed, duration or fs; grid sizes below 1;
        f_C not below the internal Nyquist rate m / (2 tau_C).
    """
    fs = config.ldv.sampling_rate_hz if fs_hz is None else fs_hz
    n_out = _check_run(duration_s, fs)
    fs = float(fs)
    plan = _plan(config, speed_kmh, fs)
    t_out = np.arange(n_out) / fs
    j_a, j_b = _step_range(plan, t_out[0], t_out[-1])
    half = _half(plan)
    pattern, sums = _pattern_for(plan, config, j_a, j_b, half, seed, task)
    per_chunk = max(1, int(CHUNK_STEPS / (plan.geometry.internal_rate_hz / fs)))
    out = np.empty(n_out)
    dt = plan.geometry.step_s
    for k0 in range(0, n_out, per_chunk):
        t_chunk = t_out[k0 : k0 + per_chunk]
        c_a, c_b = _step_range(plan, t_chunk[0], t_chunk[-1])
        filtered = apply_front_end(_raw_xi(plan, sums, pattern, c_a, c_b, half), plan.taps)
        out[k0 : k0 + t_chunk.size] = plan.resample(filtered, (c_a - 0.5) * dt, dt, t_chunk)
        if progress is not None:
            progress(k0 + t_chunk.size, n_out)
    return out


@dataclass(frozen=True)
class SpeckleDiagnostics:
    """Every stage of one simulation, on the internal time base and at fs.

    Internal arrays are indexed by detector step ``step`` (time ``time_s`` = step tau_C/m);
    ``xi_*`` at step j is the backward difference between steps j - 1 and j.

    Attributes
    ----------
    geometry
        l_C, tau_C, grid and detector sizes at this speed.
    step, time_s
        Detector steps j and their times j tau_C / m [s].
    theta_m_rad
        theta_M (Eq. 8), in [-pi/2, pi/2) as the arctan of Eq. 8 [rad].
    intensity_modulus
        |I_M| of Eq. B.5: modulus of sum_k a_k sqrt(I_Sk) exp(-i theta_Sk), a_k in m^2.
    xi_raw_m_s
        xi before filtering (Eqs. 9-10) [m/s].
    xi_filtered_m_s
        xi after the f_C low-pass, on the internal base [m/s].
    output_time_s, noise_m_s
        Output sample times k / fs and the noise at fs (what simulate_speckle returns).
    fs_hz, speed_kmh, seed, task
        The run's settings.
    """

    geometry: SpeckleGeometry
    step: np.ndarray
    time_s: np.ndarray
    theta_m_rad: np.ndarray
    intensity_modulus: np.ndarray
    xi_raw_m_s: np.ndarray
    xi_filtered_m_s: np.ndarray
    output_time_s: np.ndarray
    noise_m_s: np.ndarray
    fs_hz: float
    speed_kmh: float
    seed: int
    task: TaskKey

    @property
    def xi_time_s(self) -> np.ndarray:
        """Time each xi sample estimates d theta_M / dt at, t_j - tau_C / (2 m) [s]."""
        return self.time_s - 0.5 * self.geometry.step_s


def simulate_speckle_diagnostics(
    config: RailLdvConfig,
    speed_kmh: float,
    duration_s: float,
    *,
    fs_hz: float | None = None,
    seed: int = 0,
    task: TaskKey = 0,
) -> SpeckleDiagnostics:
    """As :func:`simulate_speckle`, keeping theta_M, |I_M| and xi before and after filtering.

    Internal arrays cover the output window plus the resampler's reach on both sides
    and are held in memory whole (about 100 bytes per internal step; m / tau_C steps per
    second of signal, 5.85 million at 20 km/h with Table B1).
    """
    fs = config.ldv.sampling_rate_hz if fs_hz is None else fs_hz
    n_out = _check_run(duration_s, fs)
    fs = float(fs)
    plan = _plan(config, speed_kmh, fs)
    t_out = np.arange(n_out) / fs
    j_a, j_b = _step_range(plan, t_out[0], t_out[-1])
    g = plan.geometry
    # The f_C low-pass on the internal base: the first stage itself, or (sampled
    # acquisition) the same kernel the sampling evaluates, on the grid.
    two_stage = plan.taps is not IDENTITY_TAPS
    shown = plan.taps if two_stage else grid_taps(plan.resample, g.internal_rate_hz)
    half = (shown.size - 1) // 2
    pattern, sums = _pattern_for(plan, config, j_a, j_b, half, seed, task)
    xi = _raw_xi(plan, sums, pattern, j_a, j_b, half)  # steps j_a - H ... j_b + H
    filtered = apply_front_end(xi, shown)  # steps j_a ... j_b
    xi = xi[half : half + filtered.size]
    stage_one = filtered if two_stage else xi
    field = detector_field(
        sums, pattern.first_column, g.grid_along, g.detector_along_cells, j_a, filtered.size
    )
    dt = g.step_s
    steps = np.arange(j_a, j_a + filtered.size, dtype=np.int64)
    theta = np.arctan2(field.imag, field.real)
    theta -= np.pi * np.floor(theta / np.pi + 0.5)
    return SpeckleDiagnostics(
        geometry=plan.geometry,
        step=steps,
        time_s=steps * dt,
        theta_m_rad=theta,
        intensity_modulus=np.abs(field) * plan.geometry.cell_area_m2,
        xi_raw_m_s=xi,
        xi_filtered_m_s=filtered,
        output_time_s=t_out,
        noise_m_s=plan.resample(stage_one, (j_a - 0.5) * dt, dt, t_out),
        fs_hz=fs,
        speed_kmh=plan.geometry.speed_kmh,
        seed=seed,
        task=task,
    )
