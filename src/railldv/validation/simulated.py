"""The simulated side of a comparison: one task per speed (picklable, for ``run_tasks``).

- **Sleeper vibration**: :func:`railldv.simulate_track` at the speed (seed fixed), the
  velocity of ``simulated_sleeper`` (default the centre one) over the same
  wheel-position window, processed exactly as the measurement: its derivative over the
  window plus the integration margin, integrated in the frequency domain with the same
  high-pass (so both sides lose the same quasi-static part below f_c, with the same
  end effects).
- **Speckle noise**: the noise that the separation extracts from a simulated LDV signal
  (Eq. 6 on interior sleepers plus :func:`railldv.simulate_speckle` at the speed, task key
  ``validation-noise-<speed>``, an independent realisation from any recording), cut into
  segments of exactly the measured segments' lengths and separated with the same
  parameters. Comparing separated with separated noise keeps the separation's own
  effect (the low-frequency part of the speckle that goes into x2) on both sides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft as sp_fft

from railldv.config import RailLdvConfig
from railldv.processing.integrate import (
    default_margin_samples,
    highpass_magnitude,
    integrate_acceleration,
)
from railldv.synthetic.lab import ballast_fill


@dataclass(frozen=True, eq=False)
class SpeedTask:
    """What to simulate at one speed."""

    config: RailLdvConfig
    speed_kmh: float
    seed: int
    simulated_sleeper: int
    half_width_spacings: float
    highpass_hz: float
    vibration: bool = True
    noise_lengths: tuple[int, ...] = ()


@dataclass(frozen=True, eq=False)
class SimulatedSpeed:
    """Result of one :class:`SpeedTask`."""

    speed_kmh: float
    velocity: np.ndarray | None  # high-passed sleeper velocity over the window [m/s]
    noise: list[np.ndarray]  # separated speckle noise per segment [m/s]


def highpass_velocity(v: np.ndarray, fs_hz: float, cutoff_hz: float, order: int = 4
                      ) -> np.ndarray:
    """Zero-phase Butterworth-magnitude high-pass by FFT (as the trackside integration)."""
    n = v.size
    n_fft = sp_fft.next_fast_len(2 * n)
    spec = sp_fft.rfft(v - v.mean(), n_fft)
    spec *= highpass_magnitude(sp_fft.rfftfreq(n_fft, 1.0 / fs_hz), cutoff_hz, order)
    return sp_fft.irfft(spec, n_fft)[:n]


def default_simulated_sleeper(config: RailLdvConfig) -> int:
    """The centre sleeper of the simulated track."""
    return config.track.n_sleepers // 2


def _window_velocity(run, task: SpeedTask) -> np.ndarray:
    cfg = run.config
    fs = 1.0 / cfg.simulation.time_step_s
    col = run.column(task.simulated_sleeper)
    half = task.half_width_spacings * cfg.track.sleeper_spacing_m
    near = np.flatnonzero(
        np.abs(run.x_contact - run.sleeper_positions[task.simulated_sleeper]) <= half)
    a, b = int(near[0]), int(near[-1]) + 1
    margin = default_margin_samples(fs, task.highpass_hz)
    lo, hi = max(0, a - margin), min(run.t.size, b + margin)
    acc = np.gradient(run.sleeper_velocity[:, col], 1.0 / fs)[lo:hi]
    return integrate_acceleration(acc, fs, task.highpass_hz)[a - lo: b - lo]


def _noise_segments(run, task: SpeedTask) -> list[np.ndarray]:
    from railldv.separation import separate_batch
    from railldv.speckle import simulate_speckle

    cfg = run.config
    fs = 1.0 / cfg.simulation.time_step_s
    signal = ballast_fill(run, run.ldv_position, 0.3)
    n_s = cfg.track.n_sleepers
    interior = np.arange(3, n_s - 3) if n_s > 8 else np.arange(n_s)
    total = int(sum(task.noise_lengths))
    speckle = simulate_speckle(cfg, task.speed_kmh, total / fs, fs_hz=fs, seed=task.seed,
                               task=f"validation-noise-{task.speed_kmh:.6g}")
    pieces, used = [], 0
    for j, n in enumerate(task.noise_lengths):
        sleeper = interior[j % interior.size]
        centre = int(np.argmin(np.abs(run.ldv_position - run.sleeper_positions[sleeper])))
        a = min(max(0, centre - n // 2), signal.size - n)
        pieces.append(signal[a: a + n] + speckle[used: used + n])
        used += n
    return [s.noise for s in separate_batch(pieces, fs, cfg.separation)]


def simulate_speed(task: SpeedTask) -> SimulatedSpeed:
    """Run one :class:`SpeedTask` (module docstring)."""
    from railldv.dynamics import simulate_track

    want_noise = bool(task.noise_lengths)
    sleepers = None if want_noise else [task.simulated_sleeper]
    run = simulate_track(task.config, task.speed_kmh, seed=task.seed, sleepers=sleepers)
    velocity = _window_velocity(run, task) if task.vibration else None
    noise = _noise_segments(run, task) if want_noise else []
    return SimulatedSpeed(task.speed_kmh, velocity, noise)
