"""A V-Track-like laboratory recording made by the simulators, for validation dry runs.

Unlike :mod:`railldv.synthetic.simple` (resonant stand-ins for the
sleepers), every ingredient here comes from railldv's models, so that
:func:`railldv.validation.validate_recording` of the recording with the same
configuration must agree with the simulator, and calibration has a known answer:

- **laps**: one simulated wheel pass per speed (:func:`railldv.simulate_track`,
  seed ``seed``, the whole rail from ``simulation.x_start_m`` to ``x_end_m``),
  one after the other. The simulated track is taken as the ring: its
  circumference is the rail length n_s d_s, so the contact position along the
  run is ``lap * n_s * d_s + x_c(t)`` and sleeper k of the run is simulated
  sleeper ``k mod n_s``;
- **encoder**: the unwrapped beam angle ``position / radius`` with
  ``radius = n_s d_s / (2 pi)`` (so one lap is 2 pi), Delta x from the config and
  the first sleeper centre at d_s / 2 (the simulator's sleeper positions);
- **LDV**: Eq. 6 (the velocity of the sleeper under the spot) where the spot is on a
  sleeper; between sleepers ``ballast_factor`` times the two neighbouring sleepers'
  velocities mixed by distance (an assumption, as in ``synth-recording``); plus
  speckle noise from :func:`railldv.simulate_speckle` at each lap's speed (task
  key ``synthetic-lab-<lap>``);
- **trackside accelerometers** on ``trackside_sleepers`` (simulated sleeper
  indices; default the centre sleeper, the one of Fig. 5a-b): the derivative of the
  simulated sleeper velocity (``numpy.gradient``) plus white sensor noise of RMS
  ``sensor_noise_m_s2``, one continuous channel over all laps.

``/truth`` holds the lap speeds and start times, the simulated sleeper of each
trackside column and the generating configuration (attribute ``config_toml``).
The sampling rate is the simulator's, 1 / ``simulation.time_step_s``; it must equal
``ldv.sampling_rate_hz``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railldv.config import LAB_PRESET, RailLdvConfig, load_config
from railldv.errors import InvalidParameterError
from railldv.processing.lab import sleeper_times_from_encoder
from railldv.recording import (
    Channel,
    Encoder,
    EncoderGeometry,
    Recording,
    TrackGeometry,
    Trackside,
)
from railldv.rng import generator


@dataclass(frozen=True)
class SimulatedLabSpec:
    """Parameters of :func:`simulated_lab_recording` (speeds in km/h, SI otherwise)."""

    speeds_kmh: tuple[float, ...] = (8.0, 12.0)
    trackside_sleepers: tuple[int, ...] | None = None  # None: the centre sleeper
    sensor_noise_m_s2: float = 0.05
    ballast_factor: float = 0.3
    speckle: bool = True
    recording_id: str = "simulated-lab"
    seed: int = 0


def _check(config: RailLdvConfig, spec: SimulatedLabSpec) -> tuple[float, tuple[int, ...]]:
    fs = 1.0 / config.simulation.time_step_s
    if not math.isclose(fs, config.ldv.sampling_rate_hz, rel_tol=1e-9):
        raise InvalidParameterError(
            f"the simulated lab recording samples at 1 / simulation.time_step_s = {fs:g} Hz, "
            f"which must equal ldv.sampling_rate_hz ({config.ldv.sampling_rate_hz:g} Hz)")
    if not spec.speeds_kmh:
        raise InvalidParameterError("speeds_kmh must list at least one lap speed")
    n_s = config.track.n_sleepers
    sleepers = (n_s // 2,) if spec.trackside_sleepers is None else tuple(spec.trackside_sleepers)
    if not sleepers or any(not 0 <= s < n_s for s in sleepers):
        raise InvalidParameterError(f"trackside_sleepers must be indices in 0..{n_s - 1}, "
                                    f"got {spec.trackside_sleepers}")
    if not (spec.sensor_noise_m_s2 >= 0 and math.isfinite(spec.sensor_noise_m_s2)):
        raise InvalidParameterError("sensor_noise_m_s2 must be finite and >= 0")
    return fs, sleepers


def ballast_fill(run, spot: np.ndarray, factor: float) -> np.ndarray:
    """Eq. 6 on the sleepers, ``factor`` x the neighbouring sleepers' mix between them."""
    d_s = run.config.track.sleeper_spacing_m
    n_s = run.sleeper_positions.size
    u = spot / d_s - 0.5  # sleeper coordinate: sleeper i centred at u = i
    i0 = np.clip(np.floor(u).astype(np.int64), 0, n_s - 1)
    i1 = np.clip(i0 + 1, 0, n_s - 1)
    w = np.clip(u - np.floor(u), 0.0, 1.0)
    rows = np.arange(spot.size)
    gap = factor * ((1 - w) * run.sleeper_velocity[rows, i0] + w * run.sleeper_velocity[rows, i1])
    return np.where(run.ldv_sleeper >= 0, run.ldv_velocity, gap)


def simulated_lab_recording(config: RailLdvConfig | str | None = None,
                            spec: SimulatedLabSpec | None = None) -> Recording:
    """A V-Track-like recording from the track and speckle simulators (module docstring)."""
    from railldv.dynamics import simulate_track
    from railldv.speckle import simulate_speckle

    cfg = config if isinstance(config, RailLdvConfig) else load_config(config or LAB_PRESET)
    spec = spec or SimulatedLabSpec()
    fs, sleepers = _check(cfg, spec)
    rng = generator(spec.seed, "synthetic-lab", spec.recording_id)
    lap_length = cfg.track.rail_length_m
    ldv, position, accel, lap_start = [], [], [], []
    n_done = 0
    for lap, speed in enumerate(spec.speeds_kmh):
        run = simulate_track(cfg, float(speed), seed=spec.seed)
        spot = run.ldv_position
        vib = ballast_fill(run, spot, spec.ballast_factor)
        if spec.speckle:
            vib = vib + simulate_speckle(cfg, float(speed), run.t.size / fs, fs_hz=fs,
                                         seed=spec.seed, task=f"synthetic-lab-{lap}")
        ldv.append(vib)
        position.append(lap * lap_length + run.x_contact)
        cols = [run.column(s) for s in sleepers]
        accel.append(np.gradient(run.sleeper_velocity[:, cols], 1.0 / fs, axis=0))
        lap_start.append(n_done / fs)
        n_done += run.t.size
    acc = np.concatenate(accel)
    acc += spec.sensor_noise_m_s2 * rng.standard_normal(acc.shape)
    contact = np.concatenate(position)
    radius = lap_length / (2 * math.pi)
    d_s = cfg.track.sleeper_spacing_m
    geometry = EncoderGeometry(radius, cfg.ldv.laser_wheel_offset_m, d_s / 2)
    encoder = Encoder(Channel(contact / radius, fs, "rad"), geometry)
    times, numbers = sleeper_times_from_encoder(encoder.angle, geometry, d_s)
    # /trackside/sleeper_indices index the camera's list: the first pass of each sleeper.
    indices = [int(np.flatnonzero(numbers % cfg.track.n_sleepers == s)[0]) for s in sleepers]
    return Recording(
        recording_id=spec.recording_id,
        ldv_velocity=Channel(np.concatenate(ldv).astype(np.float32), fs, "m/s"),
        track=TrackGeometry(d_s, cfg.track.sleeper_width_m),
        camera_sleeper_times_s=times,
        camera_reference_times_s=times[[0, -1]],
        ldv_reference_times_s=times[[0, -1]],
        trackside=Trackside(Channel(acc, fs, "m/s^2"), np.asarray(indices, np.int64)),
        encoder=encoder,
        camera_source="encoder",
        metadata={"synthetic": "railldv.synthetic.lab", "seed": spec.seed},
        truth={"lap_speed_kmh": np.asarray(spec.speeds_kmh, float),
               "lap_start_s": np.asarray(lap_start),
               "trackside_simulated_sleeper": np.asarray(sleepers, np.int64)},
        truth_attrs={"config_toml": cfg.to_toml(),
                     "sensor_noise_m_s2": float(spec.sensor_noise_m_s2)},
    )
