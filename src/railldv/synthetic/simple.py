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
and of the noise and their SNR (Eq. 13) (``rms_vibration``, ``rms_noise``,
``snr_db``); the same over the samples where the spot is on the sleeper's surface
(``*_surface``); the same over the nine offset segments at the true centres,
combined with the Gaussian weights of Section 5.3 (``*_weighted``: what the
default pipeline estimates, ballast in the outer segments included); the
resonance frequency f_i; and the clock offset and drift as attributes.

:func:`simple_lab_recording` builds a V-Track-like recording instead: the
sleeper times come from an encoder angle (``/camera`` source ``encoder``, one
clock), the LDV carries a 20 Hz mirror vibration, and a few sleepers carry a
trackside accelerometer: their vibration is one continuous process over the
whole run (the LDV sees the stretch the spot is on them), recorded as exact
derivative plus sensor noise at the LDV rate (``/truth/trackside_velocity_rms``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from railldv.config import LAB_PRESET, PROCESS_PRESET, RailLdvConfig, load_config
from railldv.metrics import nan_rms
from railldv.processing.lab import sleeper_times_from_encoder
from railldv.recording import (
    LEVEL_UNITS,
    Channel,
    Encoder,
    EncoderGeometry,
    Recording,
    TrackGeometry,
    Trackside,
)
from railldv.rng import generator
from railldv.speckle.surface import SurfaceScattering
from railldv.synthetic.parts import (
    body_vibration,
    camera_clock,
    ldv_surface_record,
    passage,
    reference_positions_m,
    sleeper_truth,
    speed_profile_m_s,
    surface_truth,
    without_camera,
)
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
    vibration_rms_m_s: float = 8e-3  # A at 15 km/h
    vibration_scatter: float = 0.5  # sigma of ln A between sleepers
    frequency_range_hz: tuple[float, float] = (110.0, 250.0)
    body_vibration: bool = True
    noise_bins: int = 6
    noise_bank_pitches: int = 6
    recording_id: str = "simple-field"
    seed: int = 0
    #: Sleeper/ballast scattering (signal level, dropouts); None: the noise alone.
    scattering: SurfaceScattering | None = None
    #: False: no /camera group (and no reference objects), for camera-free processing.
    camera: bool = True
    #: With ``scattering``: write the detector's signal strength as /ldv/signal_level.
    signal_level: bool = True
    #: "smooth" (slow-fast-slow) or "ramp" (accelerating), :func:`speed_profile_m_s`.
    speed_profile: str = "smooth"


def _resonance(x: np.ndarray, f_hz: float, fs_hz: float, zeta: float) -> np.ndarray:
    w = 2 * math.pi * f_hz
    b, a = signal.bilinear([2 * zeta * w, 0.0], [1.0, 2 * zeta * w, w * w], fs=fs_hz)
    return signal.lfilter(b, a, x)


def _resonant_process(rng: np.random.Generator, n: int, f_hz: float, fs_hz: float,
                      zeta: float = 0.05) -> np.ndarray:
    """Unit-RMS resonant random process of n samples (after a settling lead-in)."""
    lead = math.ceil(8 * fs_hz / (2 * math.pi * zeta * f_hz))
    y = _resonance(rng.standard_normal(n + lead), f_hz, fs_hz, zeta)[lead:]
    return y / nan_rms(y)


def _speed_profile(spec: SimpleFieldSpec, x_m: np.ndarray, length_m: float) -> np.ndarray:
    return speed_profile_m_s(spec.speed_min_kmh, spec.speed_max_kmh, x_m, length_m,
                             spec.speed_profile)


def _noise_bank(config: RailLdvConfig, spec: SimpleFieldSpec) -> tuple[np.ndarray, list]:
    speeds = np.linspace(spec.speed_min_kmh, spec.speed_max_kmh, spec.noise_bins)
    from railldv.speckle import simulate_speckle

    bank = []
    for b, v in enumerate(speeds):
        duration = spec.noise_bank_pitches * spec.sleeper_spacing_m / (v / KMH_PER_MS)
        bank.append(simulate_speckle(config, float(v), duration, fs_hz=spec.fs_hz,
                                     seed=spec.seed, task=f"simple-synthetic-bank-{b}"))
    return speeds, bank


@dataclass(eq=False)
class _Parts:
    t: np.ndarray  # LDV sample times [s]
    x: np.ndarray  # spot position [m]
    vib: np.ndarray  # what the LDV sees of the track [m/s]
    noise: np.ndarray  # speckle noise [m/s]
    centre_t: np.ndarray
    centre_v: np.ndarray  # [m/s]
    freqs: np.ndarray
    x_grid: np.ndarray
    t_grid: np.ndarray


def _field_parts(spec: SimpleFieldSpec, cfg: RailLdvConfig,
                 rng: np.random.Generator) -> _Parts:
    d_s, d, fs = spec.sleeper_spacing_m, spec.sleeper_width_m, spec.fs_hz
    length = (spec.n_sleepers - 1) * d_s
    # 3 pitches of lead-in and run-out around the sleepers.
    run = passage(spec.speed_min_kmh, spec.speed_max_kmh, spec.n_sleepers, d_s,
                  profile=spec.speed_profile)
    x_grid, t_grid = run.x_grid, run.t_grid
    n = int(t_grid[-1] * fs)
    t = np.arange(n) / fs
    x = np.interp(t, t_grid, x_grid)
    centres_x = np.arange(spec.n_sleepers) * d_s
    centre_v = _speed_profile(spec, centres_x, length)
    nearest = np.rint(x / d_s).astype(np.int64)
    on_sleeper = (np.abs(x - nearest * d_s) <= d / 2) & (nearest >= 0) & (
        nearest < spec.n_sleepers)
    pitch_bounds = np.searchsorted(x, (np.arange(-3, spec.n_sleepers + 3) - 0.5) * d_s)
    speeds_bank, bank = _noise_bank(cfg, spec)
    vib, noise = np.zeros(n), np.zeros(n)
    freqs = rng.uniform(*spec.frequency_range_hz, spec.n_sleepers)
    amps = spec.vibration_rms_m_s * (centre_v * KMH_PER_MS / 15.0) * np.exp(
        spec.vibration_scatter * rng.standard_normal(spec.n_sleepers))
    for p in range(len(pitch_bounds) - 1):
        a, b = int(pitch_bounds[p]), int(pitch_bounds[p + 1])
        if b <= a:
            continue
        sleeper = p - 3
        local_v = float(_speed_profile(spec, np.array([sleeper * d_s]), length)[0])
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
    return _Parts(t, x, vib, noise, np.interp(centres_x, x_grid, t_grid), centre_v, freqs,
                  x_grid, t_grid)


def simple_field_recording(spec: SimpleFieldSpec | None = None,
                           config: RailLdvConfig | None = None) -> Recording:
    """A field-like recording with known truth (see the module docstring)."""
    spec = spec or SimpleFieldSpec()
    cfg = config or load_config(PROCESS_PRESET)
    rng = generator(spec.seed, "simple-synthetic", spec.recording_id)
    parts = _field_parts(spec, cfg, rng)
    level, dropped = None, None
    if spec.scattering is not None:
        surface = ldv_surface_record(
            parts.x, np.gradient(parts.x, parts.t), spec.fs_hz, spec.sleeper_spacing_m,
            spec.sleeper_width_m, cfg.speckle, spec.scattering, spec.seed, spec.recording_id)
        parts.noise += surface.spikes_m_s
        level, dropped = surface.level, surface.dropped
    ldv = parts.vib + parts.noise
    rec = _clocks_and_truth(spec, rng, parts)
    rec.truth.update(surface_truth(parts.vib, parts.noise, parts.x, spec.n_sleepers,
                                   spec.sleeper_spacing_m, spec.sleeper_width_m,
                                   cfg.separation, spec.fs_hz))
    if level is not None:
        rec.truth["dropout_fraction"] = np.array(np.mean(dropped))
        if spec.signal_level:
            rec.signal_level = Channel(level, spec.fs_hz, LEVEL_UNITS)
    if not spec.camera:
        without_camera(rec)
    if spec.body_vibration:
        body_v, body_a = body_vibration(rng, parts.t)
        ldv += body_v
        rec.body_acceleration = Channel(body_a, spec.fs_hz, "m/s^2")
        rec.truth["body_velocity_rms_m_s"] = np.array(nan_rms(body_v))
    rec.ldv_velocity = Channel(ldv.astype(np.float32), spec.fs_hz, "m/s")
    return rec


def _clocks_and_truth(spec: SimpleFieldSpec, rng: np.random.Generator,
                      parts: _Parts) -> Recording:
    t, x_grid, t_grid, centre_t = parts.t, parts.x_grid, parts.t_grid, parts.centre_t
    offset, drift, fs = spec.clock_offset_s, spec.clock_drift, spec.fs_hz
    ref_t = np.interp(reference_positions_m(spec.n_sleepers, spec.sleeper_spacing_m,
                                            spec.n_references), x_grid, t_grid)
    clock = camera_clock(rng, centre_t, ref_t, offset_s=offset, drift=drift,
                         camera_jitter_s=spec.camera_jitter_s,
                         reference_jitter_s=spec.reference_jitter_s)
    truth = sleeper_truth(parts.vib, parts.noise, centre_t, parts.centre_v,
                          spec.sleeper_spacing_m, spec.sleeper_width_m, fs)
    return Recording(
        recording_id=spec.recording_id,
        ldv_velocity=Channel(np.zeros(t.size, np.float32), fs, "m/s"),
        track=TrackGeometry(spec.sleeper_spacing_m, spec.sleeper_width_m),
        camera_sleeper_times_s=clock.sleeper_times_s,
        camera_reference_times_s=clock.camera_reference_times_s,
        ldv_reference_times_s=clock.ldv_reference_times_s,
        metadata={"synthetic": "railldv.synthetic.simple", "seed": spec.seed},
        truth={"ldv_sleeper_times_s": centre_t, "speed_kmh": parts.centre_v * KMH_PER_MS,
               "dominant_frequency_hz": parts.freqs, **truth},
        truth_attrs={"clock_offset_s": offset, "clock_drift": drift,
                     "camera_jitter_s": spec.camera_jitter_s},
    )


@dataclass(frozen=True)
class SimpleLabSpec:
    """Parameters of :func:`simple_lab_recording` (V-Track geometry by default)."""

    n_sleepers: int = 30
    speed_min_kmh: float = 4.0
    speed_max_kmh: float = 12.0
    fs_hz: float = 100e3
    sleeper_spacing_m: float = 0.1258
    sleeper_width_m: float = 0.04
    radius_m: float = 1.5
    laser_offset_m: float = 0.063
    trackside_sleepers: tuple[int, ...] = (8, 15, 22)
    vibration_rms_m_s: float = 3e-3  # A at 8 km/h
    frequency_range_hz: tuple[float, float] = (250.0, 600.0)
    mirror_rms_m_s: float = 1e-3
    sensor_noise_m_s2: float = 0.05
    noise_bins: int = 3
    noise_bank_pitches: int = 8
    recording_id: str = "simple-lab"
    seed: int = 0


def simple_lab_recording(spec: SimpleLabSpec | None = None,
                         config: RailLdvConfig | None = None) -> Recording:
    """A V-Track-like laboratory recording with trackside accelerometers (module docstring)."""
    spec = spec or SimpleLabSpec()
    cfg = config or load_config(LAB_PRESET)
    base = SimpleFieldSpec(
        n_sleepers=spec.n_sleepers, speed_min_kmh=spec.speed_min_kmh,
        speed_max_kmh=spec.speed_max_kmh, fs_hz=spec.fs_hz,
        sleeper_spacing_m=spec.sleeper_spacing_m, sleeper_width_m=spec.sleeper_width_m,
        clock_offset_s=0.0, clock_drift=0.0, camera_jitter_s=0.0, reference_jitter_s=0.0,
        vibration_rms_m_s=spec.vibration_rms_m_s * 15.0 / 8.0,
        frequency_range_hz=spec.frequency_range_hz, body_vibration=False,
        noise_bins=spec.noise_bins, noise_bank_pitches=spec.noise_bank_pitches,
        recording_id=spec.recording_id, seed=spec.seed)
    rng = generator(spec.seed, "simple-lab", spec.recording_id)
    parts = _field_parts(base, cfg, rng)
    fs, n = spec.fs_hz, parts.t.size
    acc_cols, vel_rms = [], []
    for s_idx in spec.trackside_sleepers:
        amp = spec.vibration_rms_m_s * (parts.centre_v[s_idx] * KMH_PER_MS / 8.0)
        v = amp * _resonant_process(rng, n, float(parts.freqs[s_idx]), fs)
        on = np.abs(parts.x - s_idx * spec.sleeper_spacing_m) <= spec.sleeper_width_m / 2
        parts.vib[on] = v[on]
        acc_cols.append(np.gradient(v, 1 / fs) + spec.sensor_noise_m_s2 * rng.standard_normal(n))
        vel_rms.append(nan_rms(v))
    rec = _clocks_and_truth(base, rng, parts)
    ldv = parts.vib + parts.noise + spec.mirror_rms_m_s * math.sqrt(2) * np.sin(
        2 * math.pi * 20.0 * parts.t)
    # The encoder record spans the sleepers only (its crossings are sleepers 0..n-1).
    d_s = spec.sleeper_spacing_m
    i0, i1 = np.searchsorted(parts.x, [-0.4 * d_s, (spec.n_sleepers - 0.6) * d_s])
    angle = (parts.x[i0:i1] - spec.laser_offset_m) / spec.radius_m
    geometry = EncoderGeometry(spec.radius_m, spec.laser_offset_m, 0.0)
    encoder = Encoder(Channel(angle, fs, "rad", t0_s=i0 / fs), geometry)
    times, _ = sleeper_times_from_encoder(encoder.angle, geometry, spec.sleeper_spacing_m)
    rec.ldv_velocity = Channel(ldv.astype(np.float32), fs, "m/s")
    rec.encoder = encoder
    rec.camera_source = "encoder"
    rec.camera_sleeper_times_s = times
    rec.camera_reference_times_s = times[[0, -1]]
    rec.ldv_reference_times_s = times[[0, -1]]
    rec.trackside = Trackside(Channel(np.column_stack(acc_cols), fs, "m/s^2"),
                              np.asarray(spec.trackside_sleepers, np.int64))
    rec.truth["trackside_velocity_rms"] = np.asarray(vel_rms)
    return rec
