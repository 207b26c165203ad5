"""Step 3: zero-phase Butterworth filters (Section 3.1).

- Vibration x2: a band-pass [f_L, f_H] of x1, built as the cascade of a
  high-pass at f_L and a low-pass at f_H (each Butterworth of order
  ``filter_order``); with f_L = 0 only the low-pass at f_H.
- Small spikes xi2: a high-pass at f_H of x1 (same order).

Each filter runs forwards and backwards (zero phase, so the magnitude
response is |H|^2 and the effective order doubles), in second-order sections,
exactly like :func:`scipy.signal.sosfiltfilt` with ``padtype="odd"``: the
signal is extended at both ends by a point-symmetric copy and the filter
starts in its steady state for the first extended sample. The padding length
is ``min(N - 1, ceil(3 fs / f_c))`` samples, three periods of the cut-off, so
the start-up transient dies out inside the padding; SciPy's default (about
15 samples for order 4) is far shorter than the impulse response at cut-offs
of 50 Hz-2 kHz sampled at 100 kHz. For segments shorter than three periods
the whole segment is mirrored (N - 1 samples).

Digital Butterworth low- and high-pass filters at the same cut-off are power
complementary, |H_LP|^2 + |H_HP|^2 = 1 at every frequency, so after
zero-phase filtering LP(x1) + HP(x1) = x1 up to end effects: with f_L = 0,
x0 = x2 + xi exactly apart from those (measured in the tests).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit
from scipy import signal

from railldv.errors import InputSignalError, InvalidParameterError

#: Smallest band edge / sampling rate ratio the Butterworth designs stay regular at
#: (singular beyond about 1e-10; 80 Hz at 800 MHz is 1e-7).
MIN_RELATIVE_CUTOFF = 1e-7


@lru_cache(maxsize=64)
def butterworth(order: int, cutoff_hz: float, fs_hz: float, btype: str):
    """Cached SOS design and its steady-state initial conditions (read-only)."""
    try:
        sos = signal.butter(order, cutoff_hz, btype=btype, fs=fs_hz, output="sos")
        zi = signal.sosfilt_zi(sos)
    except (np.linalg.LinAlgError, ValueError, ZeroDivisionError) as exc:
        raise InvalidParameterError(
            f"cannot design the order-{order} {btype} Butterworth filter at {cutoff_hz} Hz "
            f"for fs_hz = {fs_hz} ({exc}); check fs_hz and the band edges") from None
    sos.setflags(write=False)
    zi.setflags(write=False)
    return sos, zi


def check_band(f_low_hz: float, f_high_hz: float, fs_hz: float) -> None:
    """Raise :class:`InvalidParameterError` unless 0 <= f_L < f_H < fs/2."""
    nyquist = fs_hz / 2.0
    if not (math.isfinite(fs_hz) and fs_hz > 0):
        raise InvalidParameterError(f"fs_hz must be finite and > 0, got {fs_hz!r}")
    if not f_high_hz < nyquist:
        raise InvalidParameterError(
            f"f_high_hz ({f_high_hz} Hz) must be below the Nyquist frequency "
            f"fs/2 = {nyquist} Hz; lower separation.f_high_hz or check fs_hz"
        )
    if not 0 <= f_low_hz < f_high_hz:
        raise InvalidParameterError(
            f"f_low_hz ({f_low_hz} Hz) must be >= 0 and below f_high_hz ({f_high_hz} Hz)"
        )
    lowest = min(f for f in (f_low_hz, f_high_hz) if f > 0)
    if lowest < MIN_RELATIVE_CUTOFF * fs_hz:
        raise InvalidParameterError(
            f"band edge {lowest} Hz is below {MIN_RELATIVE_CUTOFF:g} * fs_hz ({fs_hz} Hz): "
            "the filter cannot be designed at that ratio; check fs_hz (in Hz)"
        )


def pad_length(n_samples: int, cutoff_hz: float, fs_hz: float) -> int:
    """Odd-extension length: three periods of the cut-off, at most N - 1."""
    return max(0, min(n_samples - 1, math.ceil(3.0 * fs_hz / cutoff_hz)))


@njit(cache=True)
def _odd_extension(x, padlen):
    """x extended at both ends by ``padlen`` point-symmetric samples (scipy's ``odd_ext``)."""
    n = x.shape[0]
    ext = np.empty(n + 2 * padlen)
    for i in range(padlen):
        ext[i] = 2.0 * x[0] - x[padlen - i]
        ext[n + padlen + i] = 2.0 * x[n - 1] - x[n - 2 - i]
    ext[padlen : padlen + n] = x
    return ext


@njit(cache=True)
def _even_sections(sos, zi):
    """The cascade with an identity section (y = x, zero state) appended if the count is
    odd, so that sections run two at a time; the output is unchanged (1 x + 0 = x)."""
    n_sec = sos.shape[0]
    if n_sec % 2 == 0:
        return sos, zi
    sos2 = np.zeros((n_sec + 1, 6))
    zi2 = np.zeros((n_sec + 1, 2))
    sos2[:n_sec] = sos
    zi2[:n_sec] = zi
    sos2[n_sec, 0] = 1.0
    sos2[n_sec, 3] = 1.0
    return sos2, zi2


@njit(cache=True, inline="always")
def _biquad(sos, s, x, z0, z1):
    """One sample of section s (direct form II transposed): (y, new z0, new z1)."""
    y = sos[s, 0] * x + z0
    return y, sos[s, 1] * x - sos[s, 4] * y + z1, sos[s, 2] * x - sos[s, 5] * y


@njit(cache=True)
def _section_pair(buf, sos, zi, scale, s, forward):
    """Sections s and s+1 over ``buf`` in place in one loop.

    Each section's recursion is latency-bound; in one loop the CPU overlaps the
    two. Both start in steady state for ``scale`` (scipy scales every section's zi
    by the cascade input's first sample). Per sample the arithmetic is that of
    ``scipy.signal.sosfilt`` section by section, so the output is the same.
    """
    z0, z1 = zi[s, 0] * scale, zi[s, 1] * scale
    w0, w1 = zi[s + 1, 0] * scale, zi[s + 1, 1] * scale
    m = buf.shape[0]
    for j in range(m):
        i = j if forward else m - 1 - j
        y, z0, z1 = _biquad(sos, s, buf[i], z0, z1)
        buf[i], w0, w1 = _biquad(sos, s + 1, y, w0, w1)


@njit(cache=True)
def _section_pairs(ba, sos_a, zi_a, sa, bb, sos_b, zi_b, sb, s, forward):
    """:func:`_section_pair` of cascade a over ``ba`` and of cascade b over ``bb`` in one
    loop: four independent recursions for the CPU to overlap."""
    z0, z1 = zi_a[s, 0] * sa, zi_a[s, 1] * sa
    w0, w1 = zi_a[s + 1, 0] * sa, zi_a[s + 1, 1] * sa
    y0, y1 = zi_b[s, 0] * sb, zi_b[s, 1] * sb
    v0, v1 = zi_b[s + 1, 0] * sb, zi_b[s + 1, 1] * sb
    m = ba.shape[0]
    for j in range(m):
        i = j if forward else m - 1 - j
        ya, z0, z1 = _biquad(sos_a, s, ba[i], z0, z1)
        yb, y0, y1 = _biquad(sos_b, s, bb[i], y0, y1)
        ba[i], w0, w1 = _biquad(sos_a, s + 1, ya, w0, w1)
        bb[i], v0, v1 = _biquad(sos_b, s + 1, yb, v0, v1)


@njit(cache=True)
def sosfiltfilt_odd(sos, zi, x, padlen):
    """Zero-phase SOS filtering with odd extension; equals scipy.signal.sosfiltfilt."""
    n = x.shape[0]
    sos, zi = _even_sections(sos, zi)
    ext = _odd_extension(x, padlen)
    for forward in (True, False):
        scale = ext[0] if forward else ext[ext.shape[0] - 1]
        for s in range(0, sos.shape[0], 2):
            _section_pair(ext, sos, zi, scale, s, forward)
    return ext[padlen : padlen + n].copy()


@njit(cache=True)
def sosfiltfilt_odd_two(sos_a, zi_a, sos_b, zi_b, x, padlen):
    """``(sosfiltfilt_odd(sos_a, zi_a, x, padlen), sosfiltfilt_odd(sos_b, zi_b, x, padlen))``,
    the two cascades (equal numbers of sections) run side by side; same output."""
    n = x.shape[0]
    sos_a, zi_a = _even_sections(sos_a, zi_a)
    sos_b, zi_b = _even_sections(sos_b, zi_b)
    ea = _odd_extension(x, padlen)
    eb = ea.copy()
    last = ea.shape[0] - 1
    for forward in (True, False):
        sa = ea[0] if forward else ea[last]
        sb = eb[0] if forward else eb[last]
        for s in range(0, sos_a.shape[0], 2):
            _section_pairs(ea, sos_a, zi_a, sa, eb, sos_b, zi_b, sb, s, forward)
    return ea[padlen : padlen + n].copy(), eb[padlen : padlen + n].copy()


def zero_phase(x: np.ndarray, cutoff_hz: float, fs_hz: float, order: int, btype: str):
    """Zero-phase Butterworth ``btype`` ("lowpass"/"highpass") of a 1-D float array."""
    sos, zi = butterworth(int(order), float(cutoff_hz), float(fs_hz), btype)
    return sosfiltfilt_odd(sos, zi, x, pad_length(x.shape[0], cutoff_hz, fs_hz))


def band_pass(x: np.ndarray, fs_hz: float, f_low_hz: float, f_high_hz: float,
              order: int) -> np.ndarray:
    """The Step 3 band-pass [f_L, f_H] of a finite 1-D signal, the x2 of :func:`split_bands`.

    A low-pass at f_H, then (f_L > 0) a high-pass at f_L, each zero phase with the odd
    padding of the module docstring; bit for bit the x2 :func:`split_bands` gives. For a
    signal other than x1 filtered like the vibration (the trackside velocity of Fig. 8).
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 1 or x.shape[0] == 0 or not np.isfinite(x).all():
        raise InputSignalError(f"band_pass needs a non-empty 1-D array of finite numbers, "
                               f"got shape {x.shape}; mask dropouts (NaN) out first")
    check_band(f_low_hz, f_high_hz, fs_hz)
    out = zero_phase(x, f_high_hz, fs_hz, order, "lowpass")
    if f_low_hz > 0:
        out = zero_phase(out, f_low_hz, fs_hz, order, "highpass")
    return out


@njit(cache=True)
def step3_kernel(x1, shrunk, shrink, low_shrunk, low, low_zi, high, high_zi, pad, band_low,
                 cut, cut_zi, cut_pad):
    """(x2, xi2) of Step 3 on the scaled x1. With ``shrink``, x2 is the band-pass of
    ``shrunk`` (x1 after :func:`~railldv.separation.spectral.subtract_noise_floor` or the
    Wiener filter, equal to x1 above f_H) and xi2 = HP(x1) + LP(x1) - LP(shrunk): the
    high band plus the in-band background removed, so x0 = x2 + xi1 + xi2 holds as
    without it (the filters are linear). ``low_shrunk``: an empty array, or LP(shrunk)
    computed with exactly these ``low``, ``low_zi`` and ``pad`` where the caller has it
    already (the Wiener filter's last pass); it is used as given."""
    x2, xi2 = sosfiltfilt_odd_two(low, low_zi, high, high_zi, x1, pad)
    if shrink:
        if low_shrunk.shape[0] == 0:
            low_shrunk = sosfiltfilt_odd(low, low_zi, shrunk, pad)
        for i in range(x2.shape[0]):
            xi2[i] += x2[i] - low_shrunk[i]
        x2 = low_shrunk
    if band_low:
        x2 = sosfiltfilt_odd(cut, cut_zi, x2, cut_pad)
    return x2, xi2


def step3_settings(fs_hz: float, f_low_hz: float, f_high_hz: float, order: int, n: int):
    """The filter arguments of :func:`step3_kernel` after ``(x1, shrunk, shrink,
    low_shrunk)``."""
    low, low_zi = butterworth(int(order), float(f_high_hz), float(fs_hz), "lowpass")
    high, high_zi = butterworth(int(order), float(f_high_hz), float(fs_hz), "highpass")
    band_low = f_low_hz > 0
    if band_low:
        cut, cut_zi = butterworth(int(order), float(f_low_hz), float(fs_hz), "highpass")
        cut_pad = pad_length(n, f_low_hz, fs_hz)
    else:  # unused
        cut, cut_zi, cut_pad = low, low_zi, 0
    return (low, low_zi, high, high_zi, pad_length(n, f_high_hz, fs_hz), band_low, cut,
            cut_zi, cut_pad)


def split_bands(x1: np.ndarray, fs_hz: float, f_low_hz: float, f_high_hz: float, order: int):
    """Step 3 on one segment: (x2 = band-pass [f_L, f_H] of x1, xi2 = high-pass at f_H)."""
    x1 = np.ascontiguousarray(x1, dtype=np.float64)
    return step3_kernel(x1, x1, False, np.empty(0),
                        *step3_settings(fs_hz, f_low_hz, f_high_hz, order, x1.shape[0]))
