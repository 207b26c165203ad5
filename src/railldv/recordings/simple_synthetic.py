"""Simple synthetic recordings with known truth, for tests and ``railldv bench recordings``.

Built from simple parts rather than the track-dynamics simulator, so they are
fast and every ingredient is known exactly:

- **speed profile**: smooth, ``v(x) = v_min + (v_max - v_min) (1 - cos(2 pi x / L)) / 2``
  over the run of length L (slow at both ends, fastest in the middle); the
  spot position x(t) follows from ``t(x) = integral dx / v``;
- **sleeper vibration**: while the spot is on sleeper i (``|x - x_i| <= d / 2``)
  the LDV sees a stationary resonant random process (white noise through a
  single-mode resonator at f_i with damping ratio 0.05: a damped-oscillation
  response to continual excitation), of RMS ``A_i`` growing with speed and
  scattered lognormally between sleepers; between sleepers a weaker,
  broadband ballast response;
- **speckle noise** from :func:`railldv.speckle.simulate_speckle` (heavy-tailed
  spikes included) at the local speed. To keep the build fast, noise is
  simulated at ``noise_bins`` speeds across the range (a few metres each) and
  every sleeper pitch takes a window at a random position of the nearest
  speed's signal, scaled by ``v / v_bin`` (speckle RMS is close to linear in
  speed). Neighbouring sleepers can thus share noise stretches; the truth is
  computed from the noise actually placed;
- **LDV body vibration** (field): a few sinusoids (11, 47 and 135 Hz) added to
  the LDV velocity, and their exact derivative plus sensor noise in two
  ``/ldv/body_acceleration`` columns;
- **clocks**: camera clock ``t_cam = (t_ldv - offset) / (1 + drift)`` with
  detection jitter on each sleeper time; reference objects (joints between
  sleepers) with jitter in both clocks.

``/truth`` holds the true sleeper centre times (LDV clock), speeds [km/h], and,
over the centre segment (d / v at the true centre), the RMS of the vibration
and of the noise and their SNR (Eq. 13), the resonance frequency f_i, and the
clock offset and drift as attributes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from railldv.config import RailLdvConfig, load_config
from railldv.recordings.schema import Channel, Recording, TrackGeometry
from railldv.rng import generator
from railldv.units import KMH_PER_MS


@dataclass(frozen=True)
class SimpleFieldSpec:
    """Parameters of :func:`simple_field_recording` (SI units, speeds in km/h)."""

    n_sleepers: int = 60
    speed_min_kmh: float = 5.0
    speed_max_kmh: float = 30.0
    fs_hz: float = 100e3
    sleeper_spacing_m: float = 0.6
    sleeper_width_m: float = 0.22
    clock_offset_s: float = 0.35
    clock_drift: float = 150e-6
    camera_jitter_s: float = 2e-4
    reference_jitter_s: float = 1e-4
    n_references: int = 5
    vibration_rms_m_s: float = 3e-3  # A at 15 km/h
    vibration_scatter: float = 0.5  # sigma of ln A between sleepers
    frequency_range_hz: tuple[float, float] = (110.0, 250.0)
    body_vibration: bool = True
    noise_bins: int = 6
    noise_bank_pitches: int = 6
    recording_id: str = "simple-field"
    seed: int = 0


def _resonance(x: np.ndarray, f_hz: float, fs_hz: float, zeta: float) -> np.ndarray:
    w = 2 * math.pi * f_hz
    b, a = signal.bilinear([2 * zeta * w, 0.0], [1.0, 2 * zeta * w, w * w], fs=fs_hz)
    return signal.lfilter(b, a, x)


def _resonant_process(rng: np.random.Generator, n: int, f_hz: float, fs_hz: float,
                      zeta: float = 0.05) -> np.ndarray:
    """Unit-RMS resonant random process of n samples (after a settling lead-in)."""
    lead = math.ceil(8 * fs_hz / (2 * math.pi * zeta * f_hz))
    y = _resonance(rng.standard_normal(n + lead), f_hz, fs_hz, zeta)[lead:]
    return y / np.sqrt(np.mean(y**2))


def _speed_profile(spec: SimpleFieldSpec, x_m: np.ndarray, length_m: float) -> np.ndarray:
    lo, hi = spec.speed_min_kmh / KMH_PER_MS, spec.speed_max_kmh / KMH_PER_MS
    return lo + (hi - lo) * 0.5 * (1 - np.cos(2 * math.pi * x_m / length_m))


def _noise_bank(config: RailLdvConfig, spec: SimpleFieldSpec) -> tuple[np.ndarray, list]:
    speeds = np.linspace(spec.speed_min_kmh, spec.speed_max_kmh, spec.noise_bins)
    from railldv.speckle import simulate_speckle

    bank = []
    for b, v in enumerate(speeds):
        duration = spec.noise_bank_pitches * spec.sleeper_spacing_m / (v / KMH_PER_MS)
        bank.append(simulate_speckle(config, float(v), duration, fs_hz=spec.fs_hz,
                                     seed=spec.seed, task=f"simple-synthetic-bank-{b}"))
    return speeds, bank


def simple_field_recording(spec: SimpleFieldSpec | None = None,
                           config: RailLdvConfig | None = None) -> Recording:
    """A field-like recording with known truth (see the module docstring)."""
    spec = spec or SimpleFieldSpec()
    cfg = config or load_config("ballasted")
    rng = generator(spec.seed, "simple-synthetic", spec.recording_id)
    d_s, d, fs = spec.sleeper_spacing_m, spec.sleeper_width_m, spec.fs_hz
    length = (spec.n_sleepers - 1) * d_s
    # Position grid: 3 pitches of lead-in and run-out around the sleepers.
    x_grid = np.arange(-3 * d_s, length + 3 * d_s, 1e-3)
    v_grid = _speed_profile(spec, x_grid, length)
    t_grid = np.concatenate([[0.0], np.cumsum(np.diff(x_grid) * 2 / (v_grid[1:] + v_grid[:-1]))])
    n = int(t_grid[-1] * fs)
    t = np.arange(n) / fs
    x = np.interp(t, t_grid, x_grid)
    centres_x = np.arange(spec.n_sleepers) * d_s
    centre_t = np.interp(centres_x, x_grid, t_grid)
    centre_v = _speed_profile(spec, centres_x, length)
    nearest = np.rint(x / d_s).astype(np.int64)
    on_sleeper = (np.abs(x - nearest * d_s) <= d / 2) & (nearest >= 0) & (
        nearest < spec.n_sleepers)
    pitch_bounds = np.searchsorted(x, (np.arange(-3, spec.n_sleepers + 3) - 0.5) * d_s)

    speeds_bank, bank = _noise_bank(cfg, spec)
    vib = np.zeros(n)
    noise = np.zeros(n)
    f_lo, f_hi = spec.frequency_range_hz
    freqs = rng.uniform(f_lo, f_hi, spec.n_sleepers)
    amps = spec.vibration_rms_m_s * (centre_v * KMH_PER_MS / 15.0) * np.exp(
        spec.vibration_scatter * rng.standard_normal(spec.n_sleepers))
    for p in range(len(pitch_bounds) - 1):
        a, b = int(pitch_bounds[p]), int(pitch_bounds[p + 1])
        if b <= a:
            continue
        sleeper = p - 3
        local_v = float(_speed_profile(spec, np.array([(sleeper) * d_s]), length)[0])
        if 0 <= sleeper < spec.n_sleepers:
            vib[a:b] = amps[sleeper] * _resonant_process(rng, b - a, freqs[sleeper], fs)
        ballast = 0.25 * spec.vibration_rms_m_s * _resonant_process(rng, b - a, 60.0, fs, 0.7)
        vib[a:b] = np.where(on_sleeper[a:b], vib[a:b], ballast)
        k = int(np.argmin(np.abs(speeds_bank - local_v * KMH_PER_MS)))
        start = int(rng.integers(0, max(1, len(bank[k]) - (b - a))))
        piece = bank[k][start: start + (b - a)]
        if piece.size < b - a:  # bank shorter than a very slow pitch: wrap around
            piece = np.resize(bank[k][start:], b - a)
        noise[a:b] = piece * (local_v * KMH_PER_MS / speeds_bank[k])

    ldv = vib + noise
    rec = _clocks_and_truth(spec, rng, t, x_grid, t_grid, centre_t, centre_v, vib, noise,
                            freqs)
    if spec.body_vibration:
        body_v, body_a = _body_vibration(spec, rng, t)
        ldv += body_v
        rec.body_acceleration = Channel(body_a, fs, "m/s^2")
        rec.truth["body_velocity_rms_m_s"] = np.array(float(np.sqrt(np.mean(body_v**2))))
    rec.ldv_velocity = Channel(ldv.astype(np.float32), fs, "m/s")
    return rec


def _body_vibration(spec: SimpleFieldSpec, rng: np.random.Generator,
                    t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    components = ((11.0, 2.5e-3), (47.0, 1.0e-3), (135.0, 0.6e-3))
    vel = np.zeros_like(t)
    acc = np.zeros_like(t)
    for f, amp in components:
        phase = rng.uniform(0, 2 * math.pi)
        w = 2 * math.pi * f
        vel += amp * np.sin(w * t + phase)
        acc += amp * w * np.cos(w * t + phase)
    sensors = acc[:, None] + 0.01 * rng.standard_normal((t.size, 2))
    return vel, sensors


def _clocks_and_truth(spec: SimpleFieldSpec, rng: np.random.Generator, t: np.ndarray,
                      x_grid: np.ndarray, t_grid: np.ndarray, centre_t: np.ndarray,
                      centre_v: np.ndarray, vib: np.ndarray, noise: np.ndarray,
                      freqs: np.ndarray) -> Recording:
    offset, drift, fs = spec.clock_offset_s, spec.clock_drift, spec.fs_hz

    def to_camera(t_ldv: np.ndarray) -> np.ndarray:
        return (t_ldv - offset) / (1 + drift)

    cam = to_camera(centre_t) + spec.camera_jitter_s * rng.standard_normal(centre_t.size)
    picks = np.linspace(1, spec.n_sleepers - 3, spec.n_references).round().astype(int)
    ref_t = np.interp((picks + 0.5) * spec.sleeper_spacing_m, x_grid, t_grid)
    jitter = spec.reference_jitter_s
    ldv_ref = ref_t + jitter * rng.standard_normal(ref_t.size)
    cam_ref = to_camera(ref_t) + jitter * rng.standard_normal(ref_t.size)
    half = spec.sleeper_width_m / centre_v / 2
    lo = np.clip(np.rint((centre_t - half) * fs).astype(int), 0, t.size)
    hi = np.clip(np.rint((centre_t + half) * fs).astype(int), 0, t.size)
    rms_vib = np.array([np.sqrt(np.mean(vib[a:b] ** 2)) for a, b in zip(lo, hi, strict=True)])
    rms_noise = np.array([np.sqrt(np.mean(noise[a:b] ** 2))
                          for a, b in zip(lo, hi, strict=True)])
    return Recording(
        recording_id=spec.recording_id,
        ldv_velocity=Channel(np.zeros(t.size, np.float32), fs, "m/s"),
        track=TrackGeometry(spec.sleeper_spacing_m, spec.sleeper_width_m),
        camera_sleeper_times_s=cam, camera_reference_times_s=cam_ref,
        ldv_reference_times_s=ldv_ref,
        metadata={"synthetic": "railldv.recordings.simple_synthetic", "seed": spec.seed},
        truth={"ldv_sleeper_times_s": centre_t, "speed_kmh": centre_v * KMH_PER_MS,
               "rms_vibration": rms_vib, "rms_noise": rms_noise,
               "snr_db": 20 * np.log10(rms_vib / rms_noise),
               "dominant_frequency_hz": freqs},
        truth_attrs={"clock_offset_s": offset, "clock_drift": drift,
                     "camera_jitter_s": spec.camera_jitter_s},
    )
