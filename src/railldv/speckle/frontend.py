"""Signal-acquisition front end: low-pass FIR at f_C, then alias-free resampling to fs.

Stage 1 (Section 2.1: "a low-pass finite impulse response filter with cut-off
frequency f_C"). A Kaiser-windowed sinc on the internal time base (rate
m / tau_C), -6 dB at f_C, transition band ``FRONT_END_TRANSITION`` x f_C wide
centred on f_C, ``FRONT_END_ATTENUATION_DB`` stop-band attenuation. It has odd
length and is applied centred (zero phase, no delay). Its duration in seconds is
the same at every speed; in taps it grows with the internal rate. f_C must be
below the internal Nyquist rate m / (2 tau_C).

Stage 2 (resampling onto the measurement rate fs). The internal rate depends on
l_C and the speed and is not a rational multiple of fs, so each output sample is
the convolution of the stage-1 output with a continuous-time anti-alias kernel
evaluated at its own offsets:

    y(t_k) = sum_j g(t_k - t_j) x_j dt,

g a Kaiser-windowed sinc with pass band to 0.4 F, stop band from 0.5 F and
``RESAMPLER_ATTENUATION_DB`` attenuation, F = min(fs, internal rate): everything
that would alias (above fs / 2) is attenuated by at least that much before
sampling. g is tabulated on ``TABLE_POINTS`` points over its half width and
interpolated linearly; the relative error of that interpolation is below 1e-6
(``tests/speckle/test_frontend.py`` measures it against the exact kernel). The
output is therefore band-limited to min(f_C, 0.4-0.5 fs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.signal import firwin, kaiser_beta, kaiserord, oaconvolve
from scipy.special import i0

from railldv.errors import InvalidParameterError

FRONT_END_ATTENUATION_DB = 60.0
FRONT_END_TRANSITION = 0.2
RESAMPLER_ATTENUATION_DB = 80.0
RESAMPLER_PASS = 0.4
RESAMPLER_STOP = 0.5
TABLE_POINTS = 2**15 + 1


@lru_cache(maxsize=64)
def _front_end_taps(cutoff_hz: float, rate_hz: float) -> np.ndarray:
    nyquist = 0.5 * rate_hz
    numtaps, beta = kaiserord(FRONT_END_ATTENUATION_DB, FRONT_END_TRANSITION * cutoff_hz / nyquist)
    numtaps |= 1  # odd: a centred, zero-phase filter
    taps = firwin(numtaps, cutoff_hz, window=("kaiser", beta), fs=rate_hz)
    taps.setflags(write=False)
    return taps


def front_end_taps(cutoff_hz: float, rate_hz: float) -> np.ndarray:
    """Stage-1 FIR taps (odd length, symmetric, unit DC gain) at the internal rate.

    Raises
    ------
    InvalidParameterError
        ``cutoff_hz`` is not below the internal Nyquist rate ``rate_hz / 2``.
    """
    if not cutoff_hz < 0.5 * rate_hz:
        raise InvalidParameterError(
            f"speckle.cutoff_hz ({cutoff_hz:g} Hz) must be below the internal Nyquist rate "
            f"m/(2 tau_C) = {0.5 * rate_hz:g} Hz; raise the speed or speckle.grid_along, "
            "or lower speckle.cutoff_hz"
        )
    return _front_end_taps(float(cutoff_hz), float(rate_hz))


def apply_front_end(xi: np.ndarray, taps: np.ndarray) -> np.ndarray:
    """Zero-phase FIR: output i is centred on input i + (len(taps) - 1) / 2 ('valid' part)."""
    if xi.size < taps.size:
        raise InvalidParameterError(
            f"{xi.size} internal samples are fewer than the {taps.size} front-end taps"
        )
    return oaconvolve(xi, taps, mode="valid")


@dataclass(frozen=True)
class Resampler:
    """Continuous-time anti-alias kernel g(t), tabulated on [0, half_width_s]."""

    cutoff_hz: float
    half_width_s: float
    table: np.ndarray
    gain: float

    def kernel(self, t_s: np.ndarray) -> np.ndarray:
        """g(t) evaluated exactly (the reference for the tabulated kernel) [1/s]."""
        s = np.abs(np.asarray(t_s, dtype=float)) / self.half_width_s
        inside = s <= 1.0
        shape = _kernel_shape(np.where(inside, s, 1.0), self.cutoff_hz * self.half_width_s)
        return np.where(inside, self.gain * shape, 0.0)

    def __call__(self, x: np.ndarray, t0_s: float, dt_s: float, t_out_s: np.ndarray):
        """Resample ``x`` (sampled at t0 + j dt) at the times ``t_out_s``."""
        from railldv.speckle.kernels import resample_at

        need_lo = t_out_s[0] - self.half_width_s
        need_hi = t_out_s[-1] + self.half_width_s
        if need_lo < t0_s - dt_s or need_hi > t0_s + x.size * dt_s:
            raise InvalidParameterError("internal signal does not cover the resampling windows")
        return resample_at(x, t0_s, dt_s, t_out_s, self.half_width_s, self.table, self.gain)


def _kernel_shape(s: np.ndarray, cutoff_times_width: float) -> np.ndarray:
    """sinc(2 f_c T s) times the Kaiser window on s in [0, 1] (unnormalised)."""
    beta = kaiser_beta(RESAMPLER_ATTENUATION_DB)
    window = i0(beta * np.sqrt(np.clip(1.0 - s * s, 0.0, None))) / i0(beta)
    return np.sinc(2.0 * cutoff_times_width * s) * window


@lru_cache(maxsize=1)
def _unit_table() -> tuple[np.ndarray, float]:
    # The shape on s = |t| / T is the same at every rate: f_c T is a constant.
    transition = RESAMPLER_STOP - RESAMPLER_PASS
    width_times_f = (RESAMPLER_ATTENUATION_DB - 7.95) / (2.285 * 2.0 * math.pi * transition)
    cutoff_times_half = 0.5 * (RESAMPLER_PASS + RESAMPLER_STOP) * 0.5 * width_times_f
    s = np.linspace(0.0, 1.0, TABLE_POINTS)
    table = _kernel_shape(s, cutoff_times_half)
    table.setflags(write=False)
    return table, cutoff_times_half


def resampler(fs_hz: float, internal_rate_hz: float) -> Resampler:
    """The stage-2 anti-alias resampler from ``internal_rate_hz`` onto ``fs_hz``."""
    table, cutoff_times_half = _unit_table()
    reference = min(fs_hz, internal_rate_hz)
    cutoff = 0.5 * (RESAMPLER_PASS + RESAMPLER_STOP) * reference
    half_width = cutoff_times_half / cutoff
    # Unit DC gain: integral of g over [-T, T] is 1 (trapezoid on the fine table).
    ds = 1.0 / (TABLE_POINTS - 1)
    area = 2.0 * half_width * ds * (table.sum() - 0.5 * (table[0] + table[-1]))
    return Resampler(cutoff_hz=cutoff, half_width_s=half_width, table=table, gain=1.0 / area)
