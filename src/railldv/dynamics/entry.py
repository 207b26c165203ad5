"""Which sleepers a pass sees free of end effects (the rail ends and the entry transient).

Two effects spoil a sleeper's response near the start of a pass:

- **the rail ends.** The rail is pinned at x = 0 and x = l; within a few decay lengths
  its static deflection under the wheel is smaller than inside. Their influence falls
  as e^(-beta x); :attr:`RailLdvConfig.end_decay_length_m` = ln(100)/beta is where it is 1 %.
- **the entry transient.** A pass starts from the exact static equilibrium with the
  wheel at x_0. At the pinned end (x_0 = 0, the paper's start) the wheel then drops into
  the softer interior and sets the car body bouncing at sqrt(k_v/m_v)/(2 pi), decaying
  with the time constant 2 m_v / c_v (vtrack: 10.7 Hz, 1 s: the whole pass). Starting at
  least one decay length in (``simulation.x_start_m = "auto"``) leaves nothing to decay:
  the static state there is the interior's.

A sleeper is *clean* if, while the wheel is within the response window (1.5 sleeper
spacings) of it, the wheel is at least a decay length from both ends, off the
absorbing end sleepers (``track.absorbing_end_sleepers``), and past the
entry transient (x_0 for a clean start; otherwise x_0 plus three time constants of the
car body at the pass's speed, 5 % of its initial amplitude).
"""

from __future__ import annotations

import math

import numpy as np

from railldv.config import RailLdvConfig
from railldv.units import kmh_to_ms

#: Half-width of the response window, in sleeper spacings (Section 5.1).
WINDOW_SPACINGS = 1.5
#: Car-body time constants allowed for the entry transient to decay after an unclean start.
SETTLING_TIME_CONSTANTS = 3.0


def entry_clear_m(config: RailLdvConfig, speed_kmh: float) -> float:
    """Contact position from which the entry transient has decayed [m]."""
    x0, decay = config.x_start_m, config.end_decay_length_m
    if x0 >= decay:
        return x0
    vehicle = config.vehicle
    damping = vehicle.suspension_damping_n_s_per_m
    tau = math.inf if damping == 0 else 2.0 * vehicle.mass_kg / damping
    return max(decay, x0 + SETTLING_TIME_CONSTANTS * tau * kmh_to_ms(speed_kmh))


def clean_sleepers(config: RailLdvConfig, speed_kmh: float) -> np.ndarray:
    """0-based sleepers whose response window is free of end effects (may be empty)."""
    track = config.track
    positions = (np.arange(track.n_sleepers) + 0.5) * track.sleeper_spacing_m
    half = WINDOW_SPACINGS * track.sleeper_spacing_m
    absorbing = track.absorbing_end_sleepers * track.sleeper_spacing_m
    start = max(entry_clear_m(config, speed_kmh), absorbing)
    stop = min(config.x_end_m, track.rail_length_m - config.end_decay_length_m,
               track.rail_length_m - absorbing)
    return np.flatnonzero((positions - half >= start) & (positions + half <= stop))
