"""Signal-acquisition front end: the f_C low-pass and the sampling onto fs.

Section 2.1: "a low-pass finite impulse response filter with cut-off frequency
f_C is applied to xi(t) to resemble the signal acquisition process". The
internal time base (rate m / tau_C) depends on l_C and the speed and is not a
rational multiple of fs, so every output sample is a convolution of the
internal xi with a continuous-time kernel evaluated at its own offsets:

    y(t_k) = sum_j g(t_k - t_j) x_j dt,

g a Kaiser-windowed sinc, tabulated on ``TABLE_POINTS`` points over its half
width and interpolated linearly (relative error below 1e-6, measured in
``tests/speckle/test_frontend.py``). Two acquisition models
(``speckle.acquisition``):

``"sampled"`` (default, the paper's)
    g is the f_C low-pass itself (-6 dB at f_C, transition
    ``FRONT_END_TRANSITION`` x f_C centred on f_C, ``FRONT_END_ATTENUATION_DB``
    stop band) and y is that filtered signal sampled at fs, as a data
    acquisition card without its own anti-alias filter records the LDV's analogue
    output. With Table B1 (f_C = 100 kHz) and Delta t = 10 us (fs = 100 kHz) the
    band fs/2 ... f_C folds into the record; this is what makes f_C matter at all.
    The simulated Table 1 matches the paper's with it (docs/speckle.md).
``"anti-aliased"``
    Two stages: the f_C FIR on the internal base (odd length, centred), then a
    resampler whose g passes to 0.4 F and stops from 0.5 F with
    ``RESAMPLER_ATTENUATION_DB``, F = min(fs, internal rate): nothing aliases, and
    the record is band-limited to min(f_C, 0.4-0.5 fs).

f_C must be below the internal Nyquist rate m / (2 tau_C) in both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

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

Acquisition = Literal["sampled", "anti-aliased"]
IDENTITY_TAPS = np.ones(1)
IDENTITY_TAPS.setflags(write=False)


def check_cutoff(cutoff_hz: float, rate_hz: float) -> None:
    """f_C must lie below the internal Nyquist rate ``rate_hz / 2``."""
    if not cutoff_hz < 0.5 * rate_hz:
        raise InvalidParameterError(
            f"speckle.cutoff_hz ({cutoff_hz:g} Hz) must be below the internal Nyquist rate "
            f"m/(2 tau_C) = {0.5 * rate_hz:g} Hz; raise the speed or speckle.grid_along, "
            "or lower speckle.cutoff_hz"
        )


@lru_cache(maxsize=64)
def _front_end_taps(cutoff_hz: float, rate_hz: float) -> np.ndarray:
    nyquist = 0.5 * rate_hz
    numtaps, beta = kaiserord(FRONT_END_ATTENUATION_DB, FRONT_END_TRANSITION * cutoff_hz / nyquist)
    numtaps |= 1  # odd: a centred, zero-phase filter
    taps = firwin(numtaps, cutoff_hz, window=("kaiser", beta), fs=rate_hz)
    taps.setflags(write=False)
    return taps


def front_end_taps(cutoff_hz: float, rate_hz: float) -> np.ndarray:
    """The f_C FIR on the internal base (odd length, symmetric, unit DC gain).

    Raises
    ------
    InvalidParameterError
        ``cutoff_hz`` is not below the internal Nyquist rate ``rate_hz / 2``.
    """
    check_cutoff(cutoff_hz, rate_hz)
    return _front_end_taps(float(cutoff_hz), float(rate_hz))


def apply_front_end(xi: np.ndarray, taps: np.ndarray) -> np.ndarray:
    """Zero-phase FIR: output i is centred on input i + (len(taps) - 1) / 2 ('valid' part)."""
    if xi.size < taps.size:
        raise InvalidParameterError(
            f"{xi.size} internal samples are fewer than the {taps.size} front-end taps"
        )
    if taps is IDENTITY_TAPS:  # sampled acquisition: no internal stage, no copy
        return xi
    return oaconvolve(xi, taps, mode="valid")


@dataclass(frozen=True)
class Resampler:
    """Continuous-time low-pass kernel g(t), tabulated on [0, half_width_s]."""

    cutoff_hz: float
    half_width_s: float
    attenuation_db: float
    table: np.ndarray
    gain: float

    def kernel(self, t_s: np.ndarray) -> np.ndarray:
        """g(t) evaluated exactly (the reference for the tabulated kernel) [1/s]."""
        s = np.abs(np.asarray(t_s, dtype=float)) / self.half_width_s
        inside = s <= 1.0
        shape = _kernel_shape(np.where(inside, s, 1.0), self.cutoff_hz * self.half_width_s,
                              self.attenuation_db)
        return np.where(inside, self.gain * shape, 0.0)

    def __call__(self, x: np.ndarray, t0_s: float, dt_s: float, t_out_s: np.ndarray):
        """Resample ``x`` (sampled at t0 + j dt) at the times ``t_out_s``."""
        from railldv.speckle.kernels import resample_at

        need_lo = t_out_s[0] - self.half_width_s
        need_hi = t_out_s[-1] + self.half_width_s
        if need_lo < t0_s - dt_s or need_hi > t0_s + x.size * dt_s:
            raise InvalidParameterError("internal signal does not cover the resampling windows")
        return resample_at(x, t0_s, dt_s, t_out_s, self.half_width_s, self.table, self.gain)


def _kernel_shape(s: np.ndarray, cutoff_times_width: float, attenuation_db: float) -> np.ndarray:
    """sinc(2 f_c T s) times the Kaiser window on s in [0, 1] (unnormalised)."""
    beta = kaiser_beta(attenuation_db)
    window = i0(beta * np.sqrt(np.clip(1.0 - s * s, 0.0, None))) / i0(beta)
    return np.sinc(2.0 * cutoff_times_width * s) * window


@lru_cache(maxsize=4)
def _unit_table(pass_edge: float, stop_edge: float, attenuation_db: float
                ) -> tuple[np.ndarray, float]:
    """g on s = |t| / T for edges given as fractions of a reference rate, and f_c T / F.

    The shape on s is the same at every reference rate: f_c T is a constant. The
    Kaiser design length (A - 7.95) / (2.285 2 pi Delta f) sets T.
    """
    width_times_f = (attenuation_db - 7.95) / (2.285 * 2.0 * math.pi * (stop_edge - pass_edge))
    cutoff_times_half = 0.5 * (pass_edge + stop_edge) * 0.5 * width_times_f
    s = np.linspace(0.0, 1.0, TABLE_POINTS)
    table = _kernel_shape(s, cutoff_times_half, attenuation_db)
    table.setflags(write=False)
    return table, cutoff_times_half


def _kernel(reference_hz: float, pass_edge: float, stop_edge: float,
            attenuation_db: float) -> Resampler:
    table, cutoff_times_half = _unit_table(pass_edge, stop_edge, attenuation_db)
    cutoff = 0.5 * (pass_edge + stop_edge) * reference_hz
    half_width = cutoff_times_half / cutoff
    # Unit DC gain: integral of g over [-T, T] is 1 (trapezoid on the fine table).
    ds = 1.0 / (TABLE_POINTS - 1)
    area = 2.0 * half_width * ds * (table.sum() - 0.5 * (table[0] + table[-1]))
    return Resampler(cutoff_hz=cutoff, half_width_s=half_width, attenuation_db=attenuation_db,
                     table=table, gain=1.0 / area)


def resampler(fs_hz: float, internal_rate_hz: float) -> Resampler:
    """Anti-alias resampler from ``internal_rate_hz`` onto ``fs_hz`` (pass 0.4 F, stop 0.5 F)."""
    return _kernel(min(fs_hz, internal_rate_hz), RESAMPLER_PASS, RESAMPLER_STOP,
                   RESAMPLER_ATTENUATION_DB)


def sampling_kernel(cutoff_hz: float, internal_rate_hz: float) -> Resampler:
    """The f_C low-pass as a continuous-time kernel: evaluating it at t_k samples the
    filtered signal at t_k (``"sampled"`` acquisition)."""
    check_cutoff(cutoff_hz, internal_rate_hz)
    half = 0.5 * FRONT_END_TRANSITION
    return _kernel(cutoff_hz, 1.0 - half, 1.0 + half, FRONT_END_ATTENUATION_DB)


def grid_taps(kernel: Resampler, rate_hz: float) -> np.ndarray:
    """``kernel`` sampled on the internal grid as an odd, centred FIR with unit DC gain."""
    half = math.floor(kernel.half_width_s * rate_hz)
    taps = kernel.kernel(np.arange(-half, half + 1) / rate_hz)
    return taps / taps.sum()


def acquisition_stages(acquisition: Acquisition, cutoff_hz: float, fs_hz: float,
                       internal_rate_hz: float) -> tuple[np.ndarray, Resampler]:
    """(internal FIR taps, kernel onto fs) of an acquisition model."""
    if acquisition == "sampled":
        return IDENTITY_TAPS, sampling_kernel(cutoff_hz, internal_rate_hz)
    if acquisition == "anti-aliased":
        return front_end_taps(cutoff_hz, internal_rate_hz), resampler(fs_hz, internal_rate_hz)
    raise InvalidParameterError(
        f"speckle.acquisition must be 'sampled' or 'anti-aliased', got {acquisition!r}"
    )
