"""A realistic field-like recording from the simulators (``railldv synth-recording``).

Ingredients, each from railldv's own models:

- **speed**: a smooth profile over the sleepers,
  ``v(x) = v_min + (v_max - v_min) (1 - cos(2 pi x / L)) / 2`` (slow at both ends,
  fastest in the middle of the run of length L), or (``speed_profile = "ramp"``)
  accelerating from v_min to v_max; the spot's passage t(x) is its
  integral (:mod:`railldv.synthetic.parts`);
- **sleeper vibration** from the track-dynamics simulator: the track of
  ``config`` (``track.n_sleepers`` sleepers, seed ``seed``) is simulated at
  ``n_simulated_speeds`` speeds spread over the range
  (:func:`railldv.simulate_track`). Each recorded sleeper i takes its velocity
  from the run at the simulated speed nearest to its local speed, on a template
  sleeper j drawn at random from the simulated track's interior sleepers: the
  velocity of sleeper j (which is what the LDV sees on it, Eq. 6) over the same
  elapsed time around the moment the spot is at its centre. Taking the same
  elapsed time (rather than the same spot positions) keeps the simulated
  frequencies; the wheel is then where it would be at the simulated speed,
  which differs from the local speed by at most half the spacing of the
  simulated speeds. With ``amplitude_scaling`` (default) the template is
  multiplied by ``v_local / v_simulated``, since the simulated sleeper velocity
  grows about in proportion to speed over 5-30 km/h (``ballasted``: 0.33, 0.99
  and 1.96 mm/s RMS on a sleeper at 5, 15 and 30 km/h), which removes most of
  the steps between speed bins. Templates repeat across the run
  (n_simulated_speeds x about ``track.n_sleepers - 6`` distinct ones);
- **ballast** between sleepers: ``ballast_factor`` times the velocity of the two
  sleepers around the gap, mixed by distance (an assumption: ballast stones
  move with less amplitude than the sleepers they carry);
- **speckle noise** at the local speed of every sleeper pitch,
  :func:`railldv.simulate_speckle` with task key ``synth-recording-<pitch>``
  (heavy-tailed spikes included);
- **surface scattering** (``scattering``, on by default): concrete sleepers return
  more light than ballast, so the detector's signal level is higher and its
  dropouts (random phase steps, velocity spikes) rarer while the spot is on a
  sleeper (:mod:`railldv.speckle.surface`); the spikes are added to the noise and
  the level is written as ``/ldv/signal_level`` (``signal_level``); ``noise_scale``
  multiplies the speckle noise and the spikes (1: the simulators' level; the true SNR
  moves by exactly ``-20 log10(noise_scale)`` dB, a surface that returns more or less light);
- **LDV body vibration**: sinusoids of 11, 47 and 135 Hz added to the LDV
  velocity, with two ``/ldv/body_acceleration`` columns reading their exact
  derivative plus sensor noise;
- **clocks**: camera clock ``t_cam = (t_ldv - offset) / (1 + drift)`` with
  detection jitter on every sleeper, and joints between sleepers as reference
  objects, with jitter in both clocks. ``camera=False`` leaves out ``/camera`` and
  the reference objects (the camera-free mode finds the sleepers in the LDV signal).

``/truth`` holds the true sleeper-centre times (LDV clock), speeds [km/h], the
simulated speed and template sleeper used, and per sleeper the RMS of the
vibration and of the noise and their SNR over the centre segment (d / v), and
the same combined over Section 5.3's nine offset segments (``*_weighted``), and
over the samples where the spot is on the sleeper's surface (``*_surface``: the
truth of "how well was this sleeper measured"). ``camera_jitter_s`` and
``reference_jitter_s`` set the clock jitter; ``chainage_start_m`` and
``direction`` place the run on the line (``/track`` attrs). ``truth_series`` also keeps
the true vibration and noise sample by sample (``/truth/vibration_m_s``, ``noise_m_s``,
float32; what the SNR's error is made of, ``tools/decompose_snr.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from railldv.config import RailLdvConfig
from railldv.errors import InvalidParameterError
from railldv.metrics import nan_rms
from railldv.parallel import Execution, run_tasks
from railldv.recording import LEVEL_UNITS, Channel, Recording, TrackGeometry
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

LEAD_PITCHES = 3  # sleeper pitches before the first and after the last recorded sleeper


@dataclass(frozen=True)
class SynthSpec:
    """Parameters of :func:`synthetic_recording` (speeds in km/h, SI otherwise)."""

    n_sleepers: int = 580
    speed_min_kmh: float = 5.0
    speed_max_kmh: float = 30.0
    n_simulated_speeds: int = 6
    seed: int = 0
    clock_offset_s: float = 0.35
    clock_drift: float = 150e-6
    camera_jitter_s: float = 2e-4
    reference_jitter_s: float = 1e-4
    n_references: int = 6
    ballast_factor: float = 0.3
    amplitude_scaling: bool = True
    body_vibration: bool = True
    recording_id: str | None = None
    chainage_start_m: float | None = None
    direction: int = 1
    scattering: SurfaceScattering | None = field(default_factory=SurfaceScattering)
    signal_level: bool = True
    camera: bool = True
    speed_profile: str = "smooth"  # or "ramp" (parts.speed_profile_m_s)
    noise_scale: float = 1.0  # times the simulated speckle noise and spikes
    #: also write the true vibration and noise series (/truth/vibration_m_s, noise_m_s)
    truth_series: bool = False


    def check(self) -> None:
        if self.speed_profile not in ("smooth", "ramp"):
            raise InvalidParameterError(
                f"speed_profile must be 'smooth' or 'ramp', got {self.speed_profile!r}")
        if not (np.isfinite(self.noise_scale) and self.noise_scale > 0):
            raise InvalidParameterError(
                f"noise_scale must be finite and > 0, got {self.noise_scale}")
        if self.n_sleepers < 8:
            raise InvalidParameterError(f"n_sleepers must be >= 8, got {self.n_sleepers}")
        if not 0 < self.speed_min_kmh <= self.speed_max_kmh:
            raise InvalidParameterError(
                f"speeds must satisfy 0 < min <= max, got {self.speed_min_kmh}:"
                f"{self.speed_max_kmh} km/h")
        if self.n_simulated_speeds < 1:
            raise InvalidParameterError("n_simulated_speeds must be >= 1")
        if not (self.camera_jitter_s >= 0 and self.reference_jitter_s >= 0):
            raise InvalidParameterError("clock jitter must be >= 0")
        if self.direction not in (1, -1):
            raise InvalidParameterError(f"direction must be +1 or -1, got {self.direction}")
        if not 2 <= self.n_references <= self.n_sleepers - 4:
            raise InvalidParameterError(
                f"n_references must lie in 2..{self.n_sleepers - 4}, got {self.n_references}")


@dataclass(frozen=True)
class TemplateTask:
    """One simulation whose sleepers ``sleepers`` give templates (a picklable task)."""

    config: RailLdvConfig
    speed_kmh: float
    seed: int
    sleepers: tuple[int, ...]
    half_window_s: float
    #: record only the sleepers the templates need (j-1..j+1), not the whole track
    neighbours_only: bool = False


def sleeper_templates(task: TemplateTask) -> dict[int, tuple[np.ndarray, ...]]:
    """Velocity of sleepers j-1, j, j+1 around the time the spot is on j's centre, and
    the wheel-rail contact force at the same times: (t_rel, v_before, v_on, v_after,
    force_n)."""
    from railldv.dynamics import simulate_track

    recorded = (list(range(min(task.sleepers) - 1, max(task.sleepers) + 2))
                if task.neighbours_only else None)
    run = simulate_track(task.config, task.speed_kmh, seed=task.seed, sleepers=recorded)
    out = {}
    for j in task.sleepers:
        t_centre = float(np.interp(run.sleeper_positions[j], run.ldv_position, run.t))
        near = np.abs(run.t - t_centre) <= task.half_window_s
        cols = [run.column(k) for k in (j - 1, j, j + 1)]
        out[j] = (run.t[near] - t_centre,
                  *(run.sleeper_velocity[near, c].astype(np.float32) for c in cols),
                  run.contact_force[near].astype(np.float32))
    return out


def interior_sleepers(config: RailLdvConfig) -> np.ndarray:
    """Simulated sleepers usable as templates: whole pitch seen by the spot, 2 from the ends."""
    track = config.track
    positions = (np.arange(track.n_sleepers) + 0.5) * track.sleeper_spacing_m
    spot_lo = config.x_start_m + config.ldv.laser_wheel_offset_m
    spot_hi = config.x_end_m + config.ldv.laser_wheel_offset_m
    half = track.sleeper_spacing_m / 2
    ok = (positions - half >= spot_lo) & (positions + half <= spot_hi)
    ok[:2] = ok[-2:] = False
    out = np.flatnonzero(ok)
    if out.size == 0:
        raise InvalidParameterError(
            "the simulated track has no interior sleeper the LDV spot passes whole; "
            "use more sleepers (track.n_sleepers)")
    return out


def _noise(args: tuple[RailLdvConfig, float, float, float, int, str]) -> np.ndarray:
    from railldv.speckle import simulate_speckle

    config, speed_kmh, duration_s, fs_hz, seed, task = args
    return simulate_speckle(config, speed_kmh, duration_s, fs_hz=fs_hz, seed=seed, task=task)


def _assign(spec: SynthSpec, config: RailLdvConfig, centre_v: np.ndarray,
            rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Simulated speeds, each sleeper's nearest one (index) and its template sleeper."""
    sim = np.linspace(spec.speed_min_kmh, spec.speed_max_kmh, spec.n_simulated_speeds)
    nearest = np.argmin(np.abs(centre_v[:, None] * KMH_PER_MS - sim[None, :]), axis=1)
    templates = rng.choice(interior_sleepers(config), size=centre_v.size)
    return sim, nearest, templates


def synthetic_recording(config: RailLdvConfig, spec: SynthSpec | None = None, *,
                        execution: Execution | None = None,
                        progress: Callable[[int, int], None] | None = None) -> Recording:
    """Build the recording (see the module docstring); ``progress(done, total)`` per task."""
    spec = spec or SynthSpec()
    spec.check()
    rng = generator(spec.seed, "synth-recording")
    d_s, d = config.track.sleeper_spacing_m, config.track.sleeper_width_m
    fs = config.ldv.sampling_rate_hz
    run = passage(spec.speed_min_kmh, spec.speed_max_kmh, spec.n_sleepers, d_s, LEAD_PITCHES,
                  profile=spec.speed_profile)
    length = (spec.n_sleepers - 1) * d_s
    pitches = np.arange(-LEAD_PITCHES, spec.n_sleepers + LEAD_PITCHES)
    pitch_v = speed_profile_m_s(spec.speed_min_kmh, spec.speed_max_kmh, pitches * d_s, length,
                                spec.speed_profile)
    sim, nearest, templates = _assign(spec, config, pitch_v, rng)
    execution = execution or Execution(workers=1)
    n_tasks = len(sim) + len(pitches)

    def stage(offset: int) -> Callable[[int, int], None]:
        def report(k: int, _total: int) -> None:
            if progress is not None:
                progress(offset + k, n_tasks)
        return report

    template_tasks = []
    for b, speed in enumerate(sim):
        mine = nearest == b
        if mine.any():
            half = float(np.max(d_s / 2 / pitch_v[mine])) * 1.1
            template_tasks.append((b, TemplateTask(config, float(speed), spec.seed,
                                                    tuple(sorted(set(templates[mine]))), half)))
    found = run_tasks(sleeper_templates, [t for _, t in template_tasks], execution,
                      progress=stage(0))
    bank = {b: result for (b, _), result in zip(template_tasks, found, strict=True)}
    n = int(run.duration_s * fs)
    t = np.arange(n) / fs
    x = run.position_at(t)
    bounds = np.searchsorted(x, (pitches - 0.5) * d_s)
    bounds = np.append(bounds[1:], n)  # pitch p: samples bounds[p - 1]..bounds[p]
    starts = np.concatenate([[0], bounds[:-1]])
    noise_tasks = [(config, float(pitch_v[p] * KMH_PER_MS), max(int(b - a), 1) / fs, fs,
                    spec.seed, f"synth-recording-{int(pitches[p])}")
                   for p, (a, b) in enumerate(zip(starts, bounds, strict=True))]
    pieces = run_tasks(_noise, noise_tasks, execution, progress=stage(len(sim)))
    vib = np.zeros(n)
    noise = np.zeros(n)
    for p, (a, b) in enumerate(zip(starts, bounds, strict=True)):
        if b <= a:
            continue
        noise[a:b] = pieces[p][: b - a]
        scale = pitch_v[p] * KMH_PER_MS / sim[nearest[p]] if spec.amplitude_scaling else 1.0
        vib[a:b] = scale * _pitch_vibration(
            bank[nearest[p]][templates[p]], x[a:b] - pitches[p] * d_s,
            t[a:b] - run.time_at(pitches[p] * d_s), d, d_s, spec.ballast_factor)
    level = None
    if spec.scattering is not None:
        surface = ldv_surface_record(x, np.gradient(x, t), fs, d_s, d, config.speckle,
                                     spec.scattering, spec.seed, "synth-recording")
        noise += surface.spikes_m_s
        level = surface.level if spec.signal_level else None
    noise *= spec.noise_scale
    rec = _assemble(spec, config, rng, run, t, vib, noise, sim, nearest, templates, x)
    if level is not None:
        rec.signal_level = Channel(level, fs, LEVEL_UNITS)
    return without_camera(rec) if not spec.camera else rec


def _pitch_vibration(template: tuple[np.ndarray, ...], u_m: np.ndarray, elapsed_s: np.ndarray,
                     width_m: float, spacing_m: float, ballast_factor: float) -> np.ndarray:
    """What the LDV sees over one pitch: the sleeper while on it, ballast around it."""
    t_rel, before, on, after = template[:4]
    v_on = np.interp(elapsed_s, t_rel, on)
    # Past the sleeper's edge the spot is on ballast between it and a neighbour.
    v_next = np.where(u_m >= 0, np.interp(elapsed_s, t_rel, after),
                      np.interp(elapsed_s, t_rel, before))
    w = np.abs(u_m) / spacing_m
    ballast = ballast_factor * ((1 - w) * v_on + w * v_next)
    return np.where(np.abs(u_m) <= width_m / 2, v_on, ballast)


def _assemble(spec: SynthSpec, config: RailLdvConfig, rng: np.random.Generator, run: Any,
              t: np.ndarray, vib: np.ndarray, noise: np.ndarray, sim: np.ndarray,
              nearest: np.ndarray, templates: np.ndarray, x: np.ndarray) -> Recording:
    d_s, d = config.track.sleeper_spacing_m, config.track.sleeper_width_m
    fs = config.ldv.sampling_rate_hz
    real = slice(LEAD_PITCHES, LEAD_PITCHES + spec.n_sleepers)
    centre_x = np.arange(spec.n_sleepers) * d_s
    centre_t = run.time_at(centre_x)
    centre_v = speed_profile_m_s(spec.speed_min_kmh, spec.speed_max_kmh, centre_x,
                                 (spec.n_sleepers - 1) * d_s, spec.speed_profile)
    refs = run.time_at(reference_positions_m(spec.n_sleepers, d_s, spec.n_references))
    clock = camera_clock(rng, centre_t, refs, offset_s=spec.clock_offset_s,
                         drift=spec.clock_drift, camera_jitter_s=spec.camera_jitter_s,
                         reference_jitter_s=spec.reference_jitter_s)
    truth = sleeper_truth(vib, noise, centre_t, centre_v, d_s, d, fs)
    truth.update(surface_truth(vib, noise, x, spec.n_sleepers, d_s, d, config.separation, fs))
    if spec.truth_series:
        truth.update(vibration_m_s=vib.astype(np.float32), noise_m_s=noise.astype(np.float32))
    ldv = vib + noise
    rec = Recording(
        recording_id=spec.recording_id or f"synth-{spec.seed}",
        ldv_velocity=Channel(np.zeros(1, np.float32), fs, "m/s"),
        track=TrackGeometry(d_s, d, spec.chainage_start_m, spec.direction),
        camera_sleeper_times_s=clock.sleeper_times_s,
        camera_reference_times_s=clock.camera_reference_times_s,
        ldv_reference_times_s=clock.ldv_reference_times_s,
        metadata={"synthetic": "railldv.synthetic.field", "preset": config.preset or "",
                  "seed": spec.seed},
        truth={"ldv_sleeper_times_s": centre_t, "speed_kmh": centre_v * KMH_PER_MS,
               "simulated_speed_kmh": sim[nearest[real]],
               "template_sleeper": templates[real].astype(np.int64), **truth},
        truth_attrs={"clock_offset_s": spec.clock_offset_s, "clock_drift": spec.clock_drift,
                     "camera_jitter_s": spec.camera_jitter_s,
                     "reference_jitter_s": spec.reference_jitter_s, "seed": spec.seed,
                     "simulated_speeds_kmh": ", ".join(f"{v:g}" for v in sim),
                     "ballast_factor": spec.ballast_factor,
                     "amplitude_scaling": spec.amplitude_scaling,
                     "noise_scale": spec.noise_scale},
    )
    if spec.body_vibration:
        body_v, body_a = body_vibration(rng, t)
        ldv += body_v
        rec.body_acceleration = Channel(body_a.astype(np.float32), fs, "m/s^2")
        rec.truth["body_velocity_rms_m_s"] = np.array(nan_rms(body_v))
    rec.ldv_velocity = Channel(ldv.astype(np.float32), fs, "m/s")
    return rec
