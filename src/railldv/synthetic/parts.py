"""Shared pieces of the synthetic recordings: speed profile, clocks, LDV body, truth.

Used by :mod:`railldv.synthetic.simple` (tests, bench) and
:mod:`railldv.synthetic.field` (``railldv synth-recording``, from the
simulators).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railldv.config import SeparationParams, SpeckleParams
from railldv.metrics import nan_rms, snr_db_from_rms
from railldv.processing.segmentation import (
    combine_segment_results,
    gaussian_weights,
    segment_offsets_m,
)
from railldv.recording import Recording
from railldv.rng import generator
from railldv.speckle.surface import (
    SurfaceScattering,
    SurfaceSignal,
    mean_return,
    on_sleeper,
    surface_signal,
)
from railldv.units import KMH_PER_MS


def speed_profile_m_s(speed_min_kmh: float, speed_max_kmh: float, x_m: np.ndarray,
                      length_m: float, profile: str = "smooth") -> np.ndarray:
    """Speed along the run [m/s].

    ``"smooth"``: ``v(x) = v_min + (v_max - v_min) (1 - cos(2 pi x / L)) / 2``, slow at
    both ends; ``"ramp"``: ``v_min + (v_max - v_min) x / L``, accelerating throughout
    (held at the end speeds beyond the run).
    """
    lo, hi = speed_min_kmh / KMH_PER_MS, speed_max_kmh / KMH_PER_MS
    u = np.asarray(x_m) / length_m
    if profile == "ramp":
        return lo + (hi - lo) * np.clip(u, 0.0, 1.0)
    if profile != "smooth":
        raise ValueError(f"speed profile must be 'smooth' or 'ramp', got {profile!r}")
    return lo + (hi - lo) * 0.5 * (1 - np.cos(2 * math.pi * u))


@dataclass(frozen=True, eq=False)
class Passage:
    """The spot's passage: position on a fine grid and the time it is reached (LDV clock)."""

    x_grid: np.ndarray  # [m]
    t_grid: np.ndarray  # [s]

    @property
    def duration_s(self) -> float:
        return float(self.t_grid[-1])

    def time_at(self, x_m: np.ndarray) -> np.ndarray:
        return np.interp(x_m, self.x_grid, self.t_grid)

    def position_at(self, t_s: np.ndarray) -> np.ndarray:
        return np.interp(t_s, self.t_grid, self.x_grid)


def passage(speed_min_kmh: float, speed_max_kmh: float, n_sleepers: int,
            sleeper_spacing_m: float, lead_pitches: int = 3, step_m: float = 1e-3,
            profile: str = "smooth") -> Passage:
    """t(x) = integral dx / v(x), from ``lead_pitches`` before sleeper 0 to as many after."""
    length = (n_sleepers - 1) * sleeper_spacing_m
    x = np.arange(-lead_pitches * sleeper_spacing_m, length + lead_pitches * sleeper_spacing_m,
                  step_m)
    v = speed_profile_m_s(speed_min_kmh, speed_max_kmh, x, length, profile)
    t = np.concatenate([[0.0], np.cumsum(np.diff(x) * 2 / (v[1:] + v[:-1]))])
    return Passage(x, t)


def body_vibration(rng: np.random.Generator, t: np.ndarray, *,
                   components: tuple[tuple[float, float], ...] = (
                       (11.0, 2.5e-3), (47.0, 1.0e-3), (135.0, 0.6e-3)),
                   sensor_noise_m_s2: float = 0.01,
                   n_sensors: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """LDV head velocity (sinusoids of (f [Hz], amplitude [m/s])) and its accelerometers.

    The accelerometers read the exact derivative plus white sensor noise, one
    column per sensor.
    """
    vel = np.zeros_like(t)
    acc = np.zeros_like(t)
    for f, amp in components:
        phase = rng.uniform(0, 2 * math.pi)
        w = 2 * math.pi * f
        vel += amp * np.sin(w * t + phase)
        acc += amp * w * np.cos(w * t + phase)
    sensors = acc[:, None] + sensor_noise_m_s2 * rng.standard_normal((t.size, n_sensors))
    return vel, sensors


@dataclass(frozen=True, eq=False)
class CameraClock:
    """Camera times of the sleepers and references: ``t_cam = (t_ldv - offset) / (1 + drift)``."""

    sleeper_times_s: np.ndarray
    camera_reference_times_s: np.ndarray
    ldv_reference_times_s: np.ndarray


def camera_clock(rng: np.random.Generator, centre_t: np.ndarray, reference_t: np.ndarray, *,
                 offset_s: float, drift: float, camera_jitter_s: float,
                 reference_jitter_s: float) -> CameraClock:
    """Sleeper times in the camera clock with detection jitter; references in both clocks."""
    def to_camera(t_ldv: np.ndarray) -> np.ndarray:
        return (t_ldv - offset_s) / (1 + drift)

    cam = to_camera(centre_t) + camera_jitter_s * rng.standard_normal(centre_t.size)
    ldv_ref = reference_t + reference_jitter_s * rng.standard_normal(reference_t.size)
    cam_ref = to_camera(reference_t) + reference_jitter_s * rng.standard_normal(reference_t.size)
    return CameraClock(cam, cam_ref, ldv_ref)


def segment_rms(signal_: np.ndarray, centre_t: np.ndarray, centre_v: np.ndarray,
                width_m: float, fs_hz: float, offset_m: float = 0.0) -> np.ndarray:
    """RMS of ``signal_`` over the segment of d / v at ``offset_m`` from each true centre."""
    half = width_m / centre_v / 2
    mid = centre_t + offset_m / centre_v
    lo = np.clip(np.rint((mid - half) * fs_hz).astype(int), 0, signal_.size)
    hi = np.clip(np.rint((mid + half) * fs_hz).astype(int), 0, signal_.size)
    return np.array([nan_rms(signal_[a:b]) for a, b in zip(lo, hi, strict=True)])


def sleeper_truth(vibration: np.ndarray, noise: np.ndarray, centre_t: np.ndarray,
                  centre_v: np.ndarray, sleeper_spacing_m: float, sleeper_width_m: float,
                  fs_hz: float) -> dict[str, np.ndarray]:
    """True per-sleeper RMS and SNR: centre segment, and Section 5.3's nine weighted offsets."""
    rms_vib = segment_rms(vibration, centre_t, centre_v, sleeper_width_m, fs_hz)
    rms_noise = segment_rms(noise, centre_t, centre_v, sleeper_width_m, fs_hz)
    offsets = segment_offsets_m(sleeper_spacing_m, 9)
    vib = np.column_stack([segment_rms(vibration, centre_t, centre_v, sleeper_width_m, fs_hz,
                                       o) for o in offsets])
    noi = np.column_stack([segment_rms(noise, centre_t, centre_v, sleeper_width_m, fs_hz, o)
                           for o in offsets])
    weights = np.tile(gaussian_weights(offsets, sleeper_spacing_m), (vib.shape[0], 1))
    metrics = combine_segment_results(weights, vib, noi)
    return {"rms_vibration": rms_vib, "rms_noise": rms_noise,
            "snr_db": snr_db_from_rms(rms_vib, rms_noise),
            "rms_vibration_weighted": metrics.rms_vibration,
            "rms_noise_weighted": metrics.rms_noise, "snr_db_weighted": metrics.snr_db}


def surface_truth(vibration: np.ndarray, noise: np.ndarray, position_m: np.ndarray,
                  n_sleepers: int, sleeper_spacing_m: float, sleeper_width_m: float,
                  band: SeparationParams | None = None,
                  fs_hz: float | None = None) -> dict[str, np.ndarray]:
    """True RMS and SNR (Eq. 13) over the samples where the spot is on each sleeper's surface.

    Sleeper ``i`` is centred at ``i * sleeper_spacing_m``; its surface holds the samples
    with ``|position_m - i d_s| <= d / 2`` (``position_m`` increasing, one per sample).
    With ``band`` (the separation's parameters) and ``fs_hz`` also ``*_surface_band``: the
    vibration band-passed to [f_L, f_H] as Step 3 does (over the whole record), which is
    the part of the sleeper's motion the separation calls vibration.
    """
    centres = np.arange(n_sleepers) * sleeper_spacing_m
    lo = np.searchsorted(position_m, centres - sleeper_width_m / 2, side="left")
    hi = np.searchsorted(position_m, centres + sleeper_width_m / 2, side="right")

    def rms(x: np.ndarray) -> np.ndarray:
        return np.array([nan_rms(x[a:b]) for a, b in zip(lo, hi, strict=True)])

    vib, noi = rms(vibration), rms(noise)
    out = {"rms_vibration_surface": vib, "rms_noise_surface": noi,
           "snr_db_surface": snr_db_from_rms(vib, noi)}
    if band is not None and fs_hz is not None:
        from railldv.separation.filters import band_pass

        in_band = rms(band_pass(vibration, fs_hz, band.f_low_hz, band.f_high_hz,
                                band.filter_order))
        out.update(rms_vibration_surface_band=in_band,
                   snr_db_surface_band=snr_db_from_rms(in_band, noi))
    return out


def reference_positions_m(n_sleepers: int, sleeper_spacing_m: float,
                          n_references: int) -> np.ndarray:
    """Joints between sleepers, spread evenly over the run [m]."""
    picks = np.linspace(1, n_sleepers - 3, n_references).round().astype(int)
    return (picks + 0.5) * sleeper_spacing_m


def ldv_surface(x_m: np.ndarray, speed_m_s: np.ndarray, fs_hz: float, sleeper_spacing_m: float,
                sleeper_width_m: float, speckle: SpeckleParams,
                scattering: SurfaceScattering, seed: int, task: str,
                block: int = 0) -> SurfaceSignal:
    """Signal level and dropout spikes along the spot's path ``x_m`` (sleepers at k d_s).

    The track continues beyond the recorded sleepers, so every pitch has its sleeper.
    ``block`` numbers the stretch for its random stream (generation chunks of long
    recordings); the texture depends on position only.
    """
    sleeper = on_sleeper(x_m, sleeper_spacing_m, sleeper_width_m)
    mean = mean_return(x_m, sleeper, scattering, seed)
    tau = speckle.correlation_time_s(max(float(np.median(speed_m_s)), 1e-3))
    rng = generator(seed, "ldv-surface", task, block)
    return surface_signal(rng, mean, tau, fs_hz, speckle.wavelength_m, scattering)


def ldv_surface_record(x_m: np.ndarray, speed_m_s: np.ndarray, fs_hz: float,
                       sleeper_spacing_m: float, sleeper_width_m: float,
                       speckle: SpeckleParams, scattering: SurfaceScattering, seed: int,
                       task: str, block_rows: int = 65536) -> SurfaceSignal:
    """:func:`ldv_surface` over a whole record, block by block (tau_C at each block's speed)."""
    parts = [ldv_surface(x_m[a:a + block_rows], speed_m_s[a:a + block_rows], fs_hz,
                         sleeper_spacing_m, sleeper_width_m, speckle, scattering, seed, task,
                         a // block_rows)
             for a in range(0, len(x_m), block_rows)]
    return SurfaceSignal(np.concatenate([p.level for p in parts]),
                         np.concatenate([p.spikes_m_s for p in parts]),
                         np.concatenate([p.dropped for p in parts]))


def without_camera(rec: Recording) -> Recording:
    """Drop the camera and the reference objects (the truth keeps the sleeper times)."""
    rec.camera_sleeper_times_s = None
    rec.camera_reference_times_s = None
    rec.ldv_reference_times_s = None
    return rec
