"""Simulated train-borne LDV signals of sleepers: dynamics (Eq. 6) plus speckle noise.

The one place where a track simulation and the speckle model meet, so that
every caller (studies, examples, tests) keys the noise the same way: the
noise of sleeper ``i`` uses the streams ``(seed, "speckle", i)``, so a
sleeper sees the same surface at every speed.
"""

from __future__ import annotations

from railldv.config import RailLdvConfig
from railldv.dynamics import TrackRun, simulate_track
from railldv.speckle import SimulatedLdvSignal, add_speckle_noise


def sleeper_ldv_signal(run: TrackRun, sleeper: int, *, seed: int | None = None
                       ) -> SimulatedLdvSignal:
    """The LDV signal of ``sleeper`` in ``run``: its Eq. 6 fragment plus speckle noise.

    ``seed`` defaults to the run's own seed. The fragment is at the
    integrator's time base, fs = 1 / Delta t.
    """
    fragment = run.fragment(sleeper)
    fs_hz = 1.0 / run.config.simulation.time_step_s
    return add_speckle_noise(fragment.velocity, run.config, run.speed_kmh, fs_hz=fs_hz,
                             seed=run.seed if seed is None else seed, task=sleeper)


def simulate_ldv_signal(config: RailLdvConfig | str, speed_kmh: float, sleeper: int, *,
                        seed: int = 0) -> SimulatedLdvSignal:
    """Simulate one pass at ``speed_kmh`` and return ``sleeper``'s LDV signal with its truth."""
    run = simulate_track(config, speed_kmh, seed=seed, sleepers=[sleeper])
    return sleeper_ldv_signal(run, sleeper)
