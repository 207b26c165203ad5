"""Acceleration to velocity by frequency-domain integration with a high-pass.

Accelerometers give a(t); the pipeline needs velocity: of the LDV head (to
subtract its own vibration from the LDV signal, Section 4) and of trackside
sleepers (to compare with the LDV-separated vibration, Fig. 8).

Method (after Brandt & Brincker 2014, "Integrating time signals in frequency
domain - comparison with time domain integration", Measurement 58, 511-519):
remove the linear trend of a(t) (sensor offset and its slow drift, which would
integrate to a ramp), zero-pad to a fast FFT length of at least
``pad_factor`` times the record (so the circular wrap-around of the DFT does not
fold one end onto the other), divide by ``i 2 pi f`` and multiply by the
magnitude of a Butterworth high-pass, ``|H(f)| = 1 / sqrt(1 + (f_c / f)^(2 n))``
(zero phase, order n = 4 by default, DC set to 0), then transform back.
Integration amplifies low frequencies as 1 / f, so without the high-pass any
noise or offset near DC would drift without bound; below f_c the result is not
the velocity. Pick f_c well below the band of interest: the pipeline's default
is f_L / 4, since the separation's own high-pass at f_L removes everything
below it from the vibration anyway.

Long channels are integrated in windows on a fixed grid (:class:`WindowedIntegrator`):
window ``k`` covers core samples ``[k W, (k + 1) W)`` and is integrated with
``margin`` extra samples on each side that are then dropped, so the velocity
of any sample depends only on the channel, never on which task asked for it
(blocked and serial processing agree exactly). The margin, 3 / f_c by default,
is where the high-pass of a cut record settles; the error of the interior is
measured in the tests.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Hashable
from functools import lru_cache

import numpy as np
from scipy import fft as sp_fft

from railldv.errors import InputSignalError
from railldv.units import check_positive

#: Longest FFT whose integration gain is kept for reuse (8 MiB of gain at most per entry):
#: the windows of :class:`WindowedIntegrator` share a few lengths; a whole long record
#: integrated once would only fill the cache.
MAX_CACHED_FFT = 1 << 20


def highpass_magnitude(freq_hz: np.ndarray, cutoff_hz: float, order: int = 4) -> np.ndarray:
    """|H| of a Butterworth high-pass of ``order`` at ``cutoff_hz`` (0 at DC)."""
    f = np.abs(np.asarray(freq_hz, float))
    ratio = np.divide(cutoff_hz, f, out=np.full(f.shape, np.inf), where=f > 0)
    with np.errstate(over="ignore"):
        return 1.0 / np.sqrt(1.0 + ratio ** (2 * order))


def integrate_acceleration(acceleration: np.ndarray, fs_hz: float, highpass_hz: float, *,
                           order: int = 4, pad_factor: float = 2.0) -> np.ndarray:
    """Velocity from acceleration along axis 0 by FFT integration with a high-pass [m/s].

    Parameters
    ----------
    acceleration
        a(t) [m/s^2], shape (n,) or (n, k) (one column per sensor).
    fs_hz
        Sampling rate [Hz].
    highpass_hz
        f_c of the Butterworth high-pass magnitude applied with the 1 / (i 2 pi f)
        integration [Hz].
    order
        Order n of the high-pass magnitude.
    pad_factor
        FFT length >= pad_factor * n (zero padding against circular wrap-around).
    """
    a = np.asarray(acceleration, float)
    if a.ndim not in (1, 2) or a.shape[0] < 2:
        raise InputSignalError(f"acceleration must be (n,) or (n, k) with n >= 2, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputSignalError("acceleration contains NaN or inf")
    fs = check_positive("fs_hz", fs_hz)
    fc = check_positive("highpass_hz", highpass_hz)
    n = a.shape[0]
    t, tt = _centred_ramp(n)
    shape = (n,) + (1,) * (a.ndim - 1)
    slope = (t.reshape(shape) * a).sum(axis=0) / tt
    a = a - a.mean(axis=0) - slope * t.reshape(shape)
    n_fft = sp_fft.next_fast_len(max(n, math.ceil(pad_factor * n)), real=True)
    spectrum = sp_fft.rfft(a, n_fft, axis=0)
    spectrum *= _integration_gain(n_fft, fs, fc, order).reshape((-1,) + (1,) * (a.ndim - 1))
    return sp_fft.irfft(spectrum, n_fft, axis=0)[:n]


def _read_only_cache(design: Callable) -> Callable:
    """``design`` kept for its last few arguments, its arrays made read-only (the cache is
    shared: whoever holds a cached array must not be able to change it)."""
    @lru_cache(maxsize=4)
    def cached(*args):
        out = design(*args)
        for part in out if isinstance(out, tuple) else (out,):
            if isinstance(part, np.ndarray):
                part.setflags(write=False)
        return out
    return cached


def _design_ramp(n: int) -> tuple[np.ndarray, float]:
    t = np.arange(n, dtype=float)
    t -= t.mean()
    return t, float(t @ t)


def _centred_ramp(n: int) -> tuple[np.ndarray, float]:
    """``t = 0 ... n - 1`` minus its mean, and ``t @ t`` (the detrend's regressor)."""
    return _cached_ramp(n) if n <= MAX_CACHED_FFT else _design_ramp(n)


def _integration_gain(n_fft: int, fs_hz: float, highpass_hz: float,
                      order: int) -> np.ndarray:
    """``|H(f)| / (i 2 pi f)`` on the rfft grid of ``n_fft`` (0 at DC).

    Designed once per (length, rate, cut-off, order): the windows of a channel share it,
    and computing it cost as much as the forward FFT.
    """
    if n_fft <= MAX_CACHED_FFT:
        return _cached_gain(n_fft, fs_hz, highpass_hz, order)
    return _design_gain(n_fft, fs_hz, highpass_hz, order)


def _design_gain(n_fft: int, fs_hz: float, highpass_hz: float, order: int) -> np.ndarray:
    freq = sp_fft.rfftfreq(n_fft, 1.0 / fs_hz)
    gain = np.zeros(freq.shape, complex)
    gain[1:] = highpass_magnitude(freq[1:], highpass_hz, order) / (2j * np.pi * freq[1:])
    return gain


_cached_ramp = _read_only_cache(_design_ramp)
_cached_gain = _read_only_cache(_design_gain)


def column_mean(a: np.ndarray) -> np.ndarray:
    """``a.mean(axis=1)`` of an (n, k) float64 array, to the bit.

    numpy sums a short row in order (its pairwise sum unrolls by 8), so for k < 8 adding
    the columns one by one gives the same bits, and does not pay numpy's ~20 ns per row
    of a reduction along the contiguous axis (3.7 ms of a 16 ms integration window).
    """
    k = a.shape[1]
    if not 0 < k < 8 or a.dtype != np.float64:
        return a.mean(axis=1)
    # numpy's reduction starts from +0.0, which turns a row of -0.0 into +0.0
    out = a[:, 0] + 0.0
    for j in range(1, k):
        out += a[:, j]
    out /= k
    return out


class RecentWindows:
    """The ``size`` most recently used integrated windows, by key (least recent dropped)."""

    def __init__(self, size: int) -> None:
        self.size = int(size)
        self._items: OrderedDict[Hashable, np.ndarray] = OrderedDict()

    def get(self, key: Hashable) -> np.ndarray | None:
        found = self._items.get(key)
        if found is not None:
            self._items.move_to_end(key)
        return found

    def put(self, key: Hashable, value: np.ndarray) -> None:
        self._items[key] = value
        self._items.move_to_end(key)
        while len(self._items) > self.size:
            self._items.popitem(last=False)


def default_margin_samples(fs_hz: float, highpass_hz: float) -> int:
    """Samples dropped on each side of an integration window: 3 periods of f_c."""
    return math.ceil(3.0 * fs_hz / highpass_hz)


class WindowedIntegrator:
    """Velocity of a long acceleration channel, integrated window by window on a fixed grid.

    ``read(start, stop)`` must return acceleration rows ``start:stop`` as an
    (m,) or (m, k) array; columns are averaged (several sensors on one body).
    The last two windows are cached, since successive sleepers fall in the same
    window. With ``shared`` (a :class:`RecentWindows`) and ``channel`` (a key naming
    the channel's data, e.g. file identity and dataset) the windows are kept there
    instead, so the next integrator of the same channel (the next block task in this
    process) starts with the window the last one ended in.
    """

    def __init__(self, read: Callable[[int, int], np.ndarray], n_samples: int, fs_hz: float,
                 highpass_hz: float, *, window: int = 1 << 15, margin: int | None = None,
                 order: int = 4, shared: RecentWindows | None = None,
                 channel: Hashable = None) -> None:
        self._read = read
        self.n_samples = int(n_samples)
        self.fs_hz = float(fs_hz)
        self.highpass_hz = float(highpass_hz)
        self.window = int(window)
        self.margin = default_margin_samples(fs_hz, highpass_hz) if margin is None else margin
        self.order = order
        self._cache = shared if shared is not None and channel is not None else RecentWindows(2)
        # everything a window's velocity depends on besides k
        self._key = (channel, self.n_samples, self.fs_hz, self.highpass_hz, self.window,
                     self.margin, self.order)

    def _window_velocity(self, k: int) -> np.ndarray:
        found = self._cache.get((self._key, k))
        if found is not None:
            return found
        core_lo = k * self.window
        core_hi = min(core_lo + self.window, self.n_samples)
        lo = max(0, core_lo - self.margin)
        hi = min(self.n_samples, core_hi + self.margin)
        acc = np.asarray(self._read(lo, hi), float)
        if acc.ndim == 2:
            acc = column_mean(acc)
        if hi - lo < 2:
            vel = np.zeros(core_hi - core_lo)
        else:
            full = integrate_acceleration(acc, self.fs_hz, self.highpass_hz, order=self.order,
                                          pad_factor=1.0)
            vel = full[core_lo - lo: core_hi - lo]
        vel.setflags(write=False)  # may be shared: readers copy out of it
        self._cache.put((self._key, k), vel)
        return vel

    def velocity(self, start: int, stop: int) -> np.ndarray:
        """Integrated velocity of samples ``start:stop`` [m/s]."""
        if not 0 <= start <= stop <= self.n_samples:
            raise InputSignalError(f"samples {start}:{stop} outside 0:{self.n_samples}")
        out = np.empty(stop - start)
        pos = start
        while pos < stop:
            k = pos // self.window
            vel = self._window_velocity(k)
            a = pos - k * self.window
            b = min(stop - k * self.window, len(vel))
            out[pos - start: pos - start + b - a] = vel[a:b]
            pos += b - a
        return out

    def velocity_at(self, t0_s: float, times_s: np.ndarray) -> np.ndarray:
        """Velocity interpolated at ``times_s`` (channel clock, sample i at t0 + i / fs);
        NaN outside the channel."""
        times = np.asarray(times_s, float)
        if times.size == 0:
            return np.empty(0)
        pos = (times - t0_s) * self.fs_hz
        lo = max(0, math.floor(pos.min()))
        hi = min(self.n_samples, math.ceil(pos.max()) + 1)
        if hi - lo < 1:
            return np.full(times.shape, np.nan)
        vel = self.velocity(lo, hi)
        if hi - lo == 1:
            return np.where(np.abs(pos - lo) < 1e-9, vel[0], np.nan)
        return np.interp(pos, np.arange(lo, hi, dtype=float), vel, left=np.nan, right=np.nan)
