"""How the surface under the spot returns the laser: signal level and dropouts.

Concrete sleepers and ballast stones scatter the laser differently. The light
returned to the photodetector is a speckle field whose intensity fades as the
pattern translates (correlation time tau_C, Eq. B.9), around a mean set by the
surface: the smooth, pale concrete of a sleeper returns more than the darker,
rough and tilted ballast stones, whose mean return also changes from stone to
stone. The LDV's demodulator loses lock when the instantaneous intensity falls
below a threshold (a *dropout*): its phase is then random and the velocity
output a spike of up to ``lambda / (4 pi) * pi / 2 * fs``. Over ballast the
mean intensity is lower, so dropouts are several times more frequent (for
fully developed speckle the intensity is exponential: P(I < I_t) =
1 - exp(-I_t / <I>)). The detector's signal strength, which real LDVs output
(``/ldv/signal_level``), follows the fading amplitude.

Everything here is arrays in, arrays out; the synthetic recordings add the
spikes to the speckle noise and write the level as a channel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import oaconvolve

from railldv.errors import InvalidParameterError
from railldv.rng import generator

#: Texture cells drawn per random stream (so any stretch of track is reproducible).
TEXTURE_BLOCK = 4096


@dataclass(frozen=True)
class SurfaceScattering:
    """Mean return of sleeper and ballast and the demodulator's dropout threshold.

    Returns are relative to the concrete sleeper's mean intensity. The texture
    scatters the mean return lognormally over cells of ``texture_length_m``
    along the track (ballast stones are 30-60 mm).
    """

    sleeper_return: float = 1.0
    ballast_return: float = 0.25
    sleeper_texture_sigma: float = 0.1
    ballast_texture_sigma: float = 0.6
    texture_length_m: float = 0.04
    dropout_intensity: float = 0.04
    level_full_scale: float = 4.0
    level_noise: float = 0.01

    def check(self) -> None:
        for key in ("sleeper_return", "ballast_return", "texture_length_m",
                    "dropout_intensity", "level_full_scale"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise InvalidParameterError(f"scattering.{key} must be finite and > 0, "
                                            f"got {value!r}")
        for key in ("sleeper_texture_sigma", "ballast_texture_sigma", "level_noise"):
            if not getattr(self, key) >= 0:
                raise InvalidParameterError(f"scattering.{key} must be >= 0")


@dataclass(frozen=True, eq=False)
class SurfaceSignal:
    """Per LDV sample: signal level [fraction of full scale], dropout spike [m/s], dropped."""

    level: np.ndarray
    spikes_m_s: np.ndarray
    dropped: np.ndarray


def on_sleeper(x_m: np.ndarray, sleeper_spacing_m: float, sleeper_width_m: float,
               first_centre_m: float = 0.0) -> np.ndarray:
    """True where the spot at ``x_m`` is on a sleeper (centres ``first + k d_s``, width d)."""
    u = (np.asarray(x_m, float) - first_centre_m) / sleeper_spacing_m
    return np.abs(u - np.rint(u)) * sleeper_spacing_m <= sleeper_width_m / 2


def _texture(x_m: np.ndarray, length_m: float, seed: int, task: str) -> np.ndarray:
    """Standard normal texture on cells of ``length_m``, interpolated linearly in x."""
    cell = np.asarray(x_m, float) / length_m
    lo, hi = int(np.floor(cell.min())), int(np.floor(cell.max())) + 1
    first_block, last_block = lo // TEXTURE_BLOCK, hi // TEXTURE_BLOCK
    values = np.concatenate([generator(seed, "surface-texture", task, "-" if b < 0 else "+",
                                       abs(b)).standard_normal(TEXTURE_BLOCK)
                             for b in range(first_block, last_block + 1)])
    grid = np.arange(first_block * TEXTURE_BLOCK, (last_block + 1) * TEXTURE_BLOCK)
    return np.interp(cell, grid, values)


def mean_return(x_m: np.ndarray, sleeper: np.ndarray, scattering: SurfaceScattering,
                seed: int, task: str = "track") -> np.ndarray:
    """Mean returned intensity under the spot (sleeper or ballast, with texture)."""
    z = _texture(x_m, scattering.texture_length_m, seed, task)
    return np.where(sleeper,
                    scattering.sleeper_return * np.exp(scattering.sleeper_texture_sigma * z),
                    scattering.ballast_return * np.exp(scattering.ballast_texture_sigma * z))


def fading(rng: np.random.Generator, n: int, correlation_time_s: float,
           fs_hz: float) -> np.ndarray:
    """Unit-mean speckle intensity |a|^2 at fs, decorrelating over ``correlation_time_s``.

    a is complex Gaussian white noise smoothed by a Gaussian of standard deviation
    tau_C / 2 (so |a|^2 is exponential, fully developed speckle).
    """
    z = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    width = 0.5 * correlation_time_s * fs_hz
    if width > 0.5:
        half = math.ceil(3 * width)
        k = np.exp(-0.5 * (np.arange(-half, half + 1) / width) ** 2)
        z = oaconvolve(z, k / math.sqrt(np.sum(k * k)), mode="same")
    return 0.5 * np.abs(z) ** 2


def surface_signal(rng: np.random.Generator, mean_intensity: np.ndarray,
                   correlation_time_s: float, fs_hz: float, wavelength_m: float,
                   scattering: SurfaceScattering) -> SurfaceSignal:
    """Signal level and dropout spikes for a stretch of samples with the given mean return."""
    scattering.check()
    mean = np.asarray(mean_intensity, float)
    intensity = mean * fading(rng, mean.size, correlation_time_s, fs_hz)
    dropped = intensity < scattering.dropout_intensity
    # Lost lock: a random phase step of up to pi/2 between samples (Eq. 10's wrap).
    phase = rng.uniform(-0.5 * math.pi, 0.5 * math.pi, mean.size)
    spikes = np.where(dropped, wavelength_m / (4 * math.pi) * phase * fs_hz, 0.0)
    level = np.sqrt(intensity / scattering.level_full_scale)
    level = np.clip(level + scattering.level_noise * rng.standard_normal(mean.size), 0.0, 1.0)
    return SurfaceSignal(level.astype(np.float32), spikes, dropped)
