"""The quasi-static velocity of each sleeper: the LDV's mean while the spot is on it.

Most of a sleeper's motion under a passing wheel lies below f_L: the sleeper is pressed
into the ballast as the wheel's deflection bowl rolls over it. The spot, ahead of the
wheel by ``laser_wheel_offset_m``, sees the sleeper move at v dw/dx of the bowl at that
offset, nearly constant over the Eq. 6 window (d / v, 40 ms at 20 km/h on
``ballasted``), so the window's mean velocity measures how far the sleeper is being
pushed. A sleeper whose rail pad is missing carries almost no rail load and hardly
moves (simulated at 20 km/h on the ``ballasted`` preset, noise-free: 0.10 mm/s against
1.23 +- 0.12 mm/s for sound sleepers), a voided sleeper moves more (3.2 mm/s), a sleeper
on degraded ballast too (2.2 mm/s). The speckle noise averages out over the window's
hundreds of correlation times; what does not is the LDV head's own motion (a body
vibration of 11 Hz and 2.5 mm/s on the simulated recordings), so the body velocity,
integrated from ``/ldv/body_acceleration`` with a high-pass far below the window's
1 / (d / v), is subtracted.

The body channel is averaged over its sensors and over blocks of about 1 ms (a mean
over ``block`` samples: flat to within 3 % up to 135 Hz at 100 kHz, and the window mean
only needs the body's motion well below 1 / (d / v)), read in chunks so that a long
recording is never held whole, then integrated by one FFT (:func:`integrate_acceleration`)
with the high-pass :data:`BODY_HIGHPASS_HZ`.
"""

from __future__ import annotations

import numpy as np

from railldv.processing.integrate import column_mean, integrate_acceleration
from railldv.processing.sleeper_levels import track_window

#: High-pass of the body integration [Hz]: below the simulated body's 11 Hz and far below
#: the window's 1 / (d / v) (25 Hz at 20 km/h); the band integration's f_L / 4 (20 Hz on
#: ``ballasted``) would leave the 11-Hz motion in the window means.
BODY_HIGHPASS_HZ = 2.0
#: Rate of the block-averaged body channel [Hz] (at least: the block is fs // this).
BODY_RATE_HZ = 1000.0
#: Rows of the body channel read at once [samples].
CHUNK_ROWS = 1 << 20
#: Fewest LDV samples of a window for a mean [samples].
MIN_WINDOW_SAMPLES = 16


def block_means(signal: np.ndarray, block: int) -> np.ndarray:
    """Means over the sensors (columns) and over consecutive blocks of ``block`` rows
    (the last, partial block dropped), read ``CHUNK_ROWS`` rows at a time."""
    n_blocks = int(signal.shape[0]) // block
    out = np.empty(n_blocks)
    step = max(1, CHUNK_ROWS // block) * block
    for lo in range(0, n_blocks * block, step):
        hi = min(lo + step, n_blocks * block)
        rows = np.asarray(signal[lo:hi], float)
        if rows.ndim == 2:
            rows = column_mean(rows)  # numpy's row mean to the bit, 4x faster
        out[lo // block: hi // block] = rows.reshape(-1, block).mean(axis=1)
    return out


def body_velocity(acceleration: np.ndarray, fs_hz: float) -> tuple[np.ndarray, float]:
    """The LDV head's velocity on a grid of block means, and that grid's rate
    [m/s, Hz]; sample j is the mean over acceleration rows j b .. (j + 1) b."""
    block = max(1, int(fs_hz // BODY_RATE_HZ))
    acc = block_means(acceleration, block)
    rate = fs_hz / block
    if acc.size < 2:
        return np.zeros(acc.size), rate
    return integrate_acceleration(acc, rate, BODY_HIGHPASS_HZ), rate


def sleeper_mean_velocity(velocity: np.ndarray, fs_hz: float, t0_s: float,
                          centre_times_s: np.ndarray, speeds_m_s: np.ndarray,
                          width_m: float,
                          body: tuple[np.ndarray, float, float] | None = None) -> np.ndarray:
    """Per sleeper, the mean LDV velocity while the spot is on it, |t - t_c| <= d / (2 v)
    [m/s], less the body's mean velocity over the same time where ``body`` = (its
    velocity from :func:`body_velocity`, that grid's rate, the body channel's t0) is
    given; NaN where the window is outside the record, too short, or the centre or speed
    is unknown. ``velocity`` is the recording's samples (an array or a lazy view)."""
    out = np.full(len(centre_times_s), np.nan)
    total = int(velocity.shape[0])
    for i, (tc, v) in enumerate(zip(centre_times_s, speeds_m_s, strict=True)):
        window = track_window(tc, v, width_m, t0_s, fs_hz)
        if window is None:
            continue
        a, b = window[0], window[1] + 1
        if a < 0 or b > total or b - a < MIN_WINDOW_SAMPLES:
            continue
        out[i] = float(np.mean(np.asarray(velocity[a:b], float)))
        if body is not None:
            half_s = width_m / 2.0 / v
            out[i] -= _window_mean(body, tc - half_s, tc + half_s)
    return out


def _window_mean(body: tuple[np.ndarray, float, float], start_s: float,
                 stop_s: float) -> float:
    """Mean of the block-averaged body velocity over the blocks that overlap
    [start, stop] (NaN outside the channel)."""
    values, rate, t0 = body
    a = max(int(np.floor((start_s - t0) * rate)), 0)
    b = min(int(np.ceil((stop_s - t0) * rate)), values.size)
    return float(values[a:b].mean()) if b > a else np.nan
