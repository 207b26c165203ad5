"""Vertical rail irregularity z_e(x): white noise through a low-pass Butterworth (Section 2.3).

The profile lives on a FIXED spatial grid (``irregularity.grid_spacing_m``)
covering the whole rail plus a margin, so one seed is one physical track,
sampled the same way at every speed. Gaussian white noise of power P_r per
sample at the reference spacing (``noise_reference_spacing_m``, default
lambda_stop / 2; the variance per grid sample is scaled by reference / grid so
the spectrum does not depend on the grid) is filtered by a low-pass Butterworth IIR
designed in wavenumber (cycles per metre) with ``scipy.signal.buttord`` /
``butter`` (SOS) from lambda_pass, lambda_stop, h_stop and the allowed
passband loss. A warm-up stretch of filtered noise is discarded first, so the
profile is stationary from x = 0 (no start transient).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from railldv.config import IrregularityParams
from railldv.rng import generator

#: Grid samples added beyond each end of the rail, for interpolation at the ends.
MARGIN_SAMPLES = 16
#: The warm-up lasts until the filter's slowest pole has decayed by this factor.
WARMUP_DECAY = 1e-15


@dataclass(frozen=True)
class IrregularityProfile:
    """z_e on a uniform grid x_k = start_m + k spacing_m [m]."""

    start_m: float
    spacing_m: float
    z_m: np.ndarray

    @property
    def x_m(self) -> np.ndarray:
        return self.start_m + self.spacing_m * np.arange(self.z_m.size)

    def at(self, x_m: np.ndarray) -> np.ndarray:
        """z_e(x) by linear interpolation between grid samples [m]."""
        return np.interp(np.asarray(x_m, dtype=float), self.x_m, self.z_m)


def sampling_wavenumber(params: IrregularityParams) -> float:
    """Grid sampling rate in wavenumber, 1 / grid_spacing [1/m]."""
    return 1.0 / params.grid_spacing_m


def design_filter(params: IrregularityParams) -> np.ndarray:
    """Second-order sections of the low-pass Butterworth in wavenumber (1/lambda).

    The order is the smallest that loses at most ``passband_ripple_db`` at
    1/lambda_pass and attenuates at least ``stopband_attenuation_db`` at
    1/lambda_stop (``scipy.signal.buttord``). The natural wavenumber is then
    set so that the attenuation at 1/lambda_stop is exactly h_stop (the
    stopband is matched exactly, as MATLAB's ``designfilt`` does for
    Butterworth designs; ``buttord`` alone would match the passband edge and
    overshoot h_stop by rounding up the order); the loss at 1/lambda_pass is
    then at most the allowed ripple.
    """
    fs = sampling_wavenumber(params)
    k_pass, k_stop = 1.0 / params.passband_wavelength_m, 1.0 / params.stopband_wavelength_m
    order, _ = signal.buttord(
        k_pass, k_stop, params.passband_ripple_db, params.stopband_attenuation_db, fs=fs
    )
    # bilinear transform: match the analogue prototype at the pre-warped stopband edge
    warped_stop = math.tan(math.pi * k_stop / fs)
    stop_gain = 10.0 ** (params.stopband_attenuation_db / 10.0) - 1.0
    warped_natural = warped_stop / stop_gain ** (1.0 / (2 * order))
    natural = fs / math.pi * math.atan(warped_natural)
    return signal.butter(order, natural, btype="low", output="sos", fs=fs)


def noise_variance_m2(params: IrregularityParams) -> float:
    """Variance of the white noise per grid sample [m^2].

    P_r is the power per sample at the reference spacing (default
    lambda_stop / 2); per grid sample the variance is scaled by
    reference / grid so that the profile's spectrum does not depend on the
    numerical grid.
    """
    return 10.0 ** (params.noise_power_dbw / 10.0) * params.reference_spacing_m / (
        params.grid_spacing_m
    )


def designed_psd(params: IrregularityParams, wavenumber: np.ndarray) -> np.ndarray:
    """One-sided PSD of the designed profile, 2 sigma^2 dx |H(k)|^2 [m^2 / (1/m)]."""
    sos = design_filter(params)
    _, h = signal.sosfreqz(sos, worN=np.asarray(wavenumber, dtype=float),
                           fs=sampling_wavenumber(params))
    return 2.0 * noise_variance_m2(params) * params.grid_spacing_m * np.abs(h) ** 2


def warmup_samples(sos: np.ndarray) -> int:
    """Samples for the filter's initial state to decay by ``WARMUP_DECAY``."""
    _, poles, _ = signal.sos2zpk(sos)
    radius = float(np.max(np.abs(poles))) if poles.size else 0.0
    if radius <= 0.0:
        return 0
    return math.ceil(math.log(WARMUP_DECAY) / math.log(radius))


@functools.lru_cache(maxsize=16)
def _filter_and_warmup(params: IrregularityParams) -> tuple[np.ndarray, int]:
    """(sos, warm-up samples) of ``params``, designed once per parameter set (frozen)."""
    sos = design_filter(params)
    sos.setflags(write=False)
    return sos, warmup_samples(sos)


def generate_profile(params: IrregularityParams, length_m: float, seed: int):
    """The rail irregularity over [0, length_m] (plus margins) for ``seed``.

    With ``params.enabled`` false the rail is smooth (z_e = 0). The draws come
    from ``railldv.rng.generator(seed, "irregularity")``. One seed is one track at
    every speed, so the last few profiles are kept (read-only; measured 1.7 ms of a
    ``vtrack`` pass at 20 km/h, 2.6 ms on ``ballasted``).
    """
    return _cached_profile(params, float(length_m), int(seed))


@functools.lru_cache(maxsize=4)
def _cached_profile(params: IrregularityParams, length_m: float, seed: int):
    profile = _draw_profile(params, length_m, seed)
    profile.z_m.setflags(write=False)
    return profile


def _draw_profile(params: IrregularityParams, length_m: float, seed: int):
    dx = params.grid_spacing_m
    n_grid = math.ceil(length_m / dx) + 1 + 2 * MARGIN_SAMPLES
    start = -MARGIN_SAMPLES * dx
    if not params.enabled:
        return IrregularityProfile(start, dx, np.zeros(n_grid))
    sos, n_warm = _filter_and_warmup(params)
    noise = generator(seed, "irregularity").standard_normal(n_warm + n_grid)
    noise *= math.sqrt(noise_variance_m2(params))
    profile = signal.sosfilt(sos.copy(), noise)[n_warm:]  # sosfilt needs a writable sos
    return IrregularityProfile(start, dx, np.ascontiguousarray(profile))
