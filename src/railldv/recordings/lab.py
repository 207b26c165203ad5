"""Laboratory (V-Track) mode: sleeper-centre times from the beam's encoder angle.

In V-Track (Section 2.2) the beam's angular position is recorded with the LDV
signal, on the same clock. The contact point moves ``radius_m * angle_rad``
along the ring track, the laser spot is ``laser_offset_m`` (Delta x) ahead of
it, and sleeper ``k`` is centred at ``first_sleeper_centre_m + k * d_s``. The
times at which the spot crosses the sleeper centres replace the camera of the
field set-up.
"""

from __future__ import annotations

import numpy as np

from railldv.errors import RecordingError
from railldv.recordings.schema import Channel, EncoderGeometry


def spot_position_m(angle_rad: np.ndarray, geometry: EncoderGeometry) -> np.ndarray:
    """Laser-spot position along the track: radius * angle + Delta x [m]."""
    return geometry.radius_m * np.asarray(angle_rad, float) + geometry.laser_offset_m


def sleeper_times_from_encoder(angle: Channel, geometry: EncoderGeometry,
                               sleeper_spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Times at which the laser spot passes each sleeper centre (LDV clock).

    The angle must be unwrapped (cumulative over laps) and increasing; short
    plateaus from encoder quantisation are allowed. Crossing times are linearly
    interpolated between samples.

    Returns
    -------
    (times_s, sleeper_numbers)
        Crossing times [s] and the sleeper number ``k`` of each (counting along
        the run, so lap ``j`` of a ring of ``n`` sleepers repeats ``k mod n``).
    """
    position = spot_position_m(np.asarray(angle.data[:], float), geometry)
    if position.size < 2 or not np.all(np.isfinite(position)):
        raise RecordingError("/encoder/angle_rad: needs at least 2 finite samples")
    running = np.maximum.accumulate(position)
    if np.any(running - position > 0.5 * sleeper_spacing_m):
        raise RecordingError(
            "/encoder/angle_rad: the spot position runs backwards by more than half a "
            "sleeper spacing; give an unwrapped angle that increases with travel"
        )
    first = geometry.first_sleeper_centre_m
    k_lo = int(np.ceil((running[0] - first) / sleeper_spacing_m))
    k_hi = int(np.floor((running[-1] - first) / sleeper_spacing_m))
    numbers = np.arange(k_lo, k_hi + 1)
    centres = first + numbers * sleeper_spacing_m
    # First sample at or beyond each centre; interpolate from the one before it.
    after = np.clip(np.searchsorted(running, centres, side="left"), 1, len(running) - 1)
    x0, x1 = running[after - 1], running[after]
    frac = np.divide(centres - x0, x1 - x0, out=np.zeros_like(centres), where=x1 > x0)
    index = after - 1 + np.clip(frac, 0.0, 1.0)
    times = angle.t0_s + index / angle.fs_hz
    keep = np.concatenate([[True], np.diff(times) > 0])
    return times[keep], numbers[keep]
