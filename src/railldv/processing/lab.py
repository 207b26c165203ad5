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
from railldv.recording import Recording, sleeper_times_from_encoder, spot_position_m

__all__ = ["lab_centre_times", "sleeper_times_from_encoder", "spot_position_m"]


def lab_centre_times(rec: Recording) -> np.ndarray:
    """Sleeper-centre times of a laboratory recording from its encoder (checked against the
    stored ``/camera/sleeper_times_s``)."""
    times, _ = sleeper_times_from_encoder(rec.encoder.angle, rec.encoder.geometry,
                                          rec.track.sleeper_spacing_m)
    stored = np.asarray(rec.camera_sleeper_times_s, float)
    tolerance = 1.0 / rec.encoder.angle.fs_hz
    if times.shape != stored.shape or np.max(np.abs(times - stored)) > tolerance:
        raise RecordingError(
            f"{rec.source}: /camera/sleeper_times_s (source 'encoder', {stored.size} sleepers) "
            f"disagree with the {times.size} crossings of /encoder/angle_rad; re-import the "
            "recording from the encoder")
    return times
