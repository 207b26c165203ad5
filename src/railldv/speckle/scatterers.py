"""A second speckle model: random point scatterers under a moving Gaussian beam.

Physically different from Appendix B's grid of speckle cells (Rothberg 2006;
Goodman, *Speckle Phenomena in Optics*, ch. 3-4): the rail head is a rough
surface of independent point scatterers, scatterer k at (x_k, y_k) with a
random phase phi_k uniform in [0, 2 pi) (surface height on the scale of the
wavelength) and unit amplitude. A Gaussian beam of 1/e^2 intensity diameter
``spot_diameter_m`` (radius w = d / 2) moves along x at the vehicle speed v.
With heterodyne detection and a mode-matched local oscillator the detected
complex field is the overlap of illumination and LO back-projection, both
Gaussian, so each scatterer is weighted by the square of the beam amplitude:

    E(t) = sum_k exp(i phi_k) exp(-2 ((x_k - v t)^2 + y_k^2) / w^2)   (+ carrier noise)

With many scatterers in the spot E is circular complex Gaussian (fully
developed speckle): the intensity |E|^2 is exponentially distributed and the
field's autocorrelation is, in closed form,

    <E(t) E*(t + tau)> / <|E|^2> = exp(-(v tau)^2 / w^2),

a decorrelation length of w = d / 2 (1/e), a time of w / v. The demodulator
reports the Doppler velocity lambda / (4 pi) d theta / dt of the phase theta =
arg E: the unwrapped phase increment over each output sample divided by the
sample interval (the mean over the sample, an ideal integrate-and-dump front
end). Speckle noise, pseudo-vibration and spikes arise by themselves: theta
wanders as scatterers enter and leave the spot, and jumps where |E| fades
through zero. Additive complex white carrier noise of ``carrier_snr_db`` below
the mean intensity makes the phase random during deep fades; samples where the
detected intensity falls below ``dropout_fraction`` of its mean are flagged
(a signal-level dropout, reported as NaN by :func:`scatterer_ldv_noise`).

Every draw comes from ``generator(seed, "scatterers", task, ...)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from railldv.errors import InvalidParameterError
from railldv.rng import generator
from railldv.units import check_positive, check_speed_kmh

#: Beam weight ignored beyond this many radii (exp(-2 * 3^2) = 1.5e-8).
_REACH_RADII = 3.0


@dataclass(frozen=True)
class ScattererBeam:
    """Settings of the scatterer model (module docstring).

    Attributes
    ----------
    spot_diameter_m : d, 1/e^2 intensity diameter of the beam on the rail [m].
    wavelength_m : lambda [m].
    scatterers_per_spot : mean number of scatterers in a disc of radius w [-].
    oversampling : internal field steps per output sample [-].
    carrier_snr_db : mean intensity over the carrier noise power [dB].
    dropout_fraction : intensity / mean below which a sample is a dropout [-].
    """

    spot_diameter_m: float = 0.19e-3
    wavelength_m: float = 1550e-9
    scatterers_per_spot: float = 30.0
    oversampling: int = 16
    carrier_snr_db: float = 30.0
    dropout_fraction: float = 1e-3

    def __post_init__(self) -> None:
        check_positive("spot_diameter_m", self.spot_diameter_m)
        check_positive("wavelength_m", self.wavelength_m)
        check_positive("scatterers_per_spot", self.scatterers_per_spot)
        if not (isinstance(self.oversampling, int) and self.oversampling >= 1):
            raise InvalidParameterError(
                f"oversampling must be an integer >= 1, got {self.oversampling!r}")
        if not math.isfinite(self.carrier_snr_db):
            raise InvalidParameterError(f"carrier_snr_db must be finite, got {self.carrier_snr_db}")
        if not 0 <= self.dropout_fraction < 1:
            raise InvalidParameterError(
                f"dropout_fraction must be in [0, 1), got {self.dropout_fraction}")

    @property
    def radius_m(self) -> float:
        """w = d / 2, the 1/e^2 intensity radius and the field's 1/e decorrelation length [m]."""
        return 0.5 * self.spot_diameter_m

    def correlation_time_s(self, speed_kmh: float) -> float:
        """w / v: the 1/e decorrelation time of the field [s]."""
        return self.radius_m / (check_speed_kmh(speed_kmh) / 3.6)


@dataclass(frozen=True)
class ScattererField:
    """The detected field on the internal time base and the noise at fs.

    Attributes
    ----------
    field : E(t) at t = j dt, dt = 1 / (fs * oversampling), with carrier noise [-].
    step_s : dt [s].
    noise_m_s : Doppler velocity noise per output sample [m/s] (finite everywhere).
    dropout : output samples whose mean detected intensity is below the dropout level.
    """

    field: np.ndarray
    step_s: float
    noise_m_s: np.ndarray
    dropout: np.ndarray


@njit(cache=True)
def _beam_field(xs, weight_y, phase, v_dt, n_steps, inv_w2, reach):
    """sum_k exp(i phi_k) w_y,k exp(-2 (x_k - v t_j)^2 / w^2) for j < n_steps; xs sorted."""
    out = np.zeros(n_steps, dtype=np.complex128)
    re = np.cos(phase) * weight_y
    im = np.sin(phase) * weight_y
    lo = 0
    n = xs.shape[0]
    for j in range(n_steps):
        centre = j * v_dt
        while lo < n and xs[lo] < centre - reach:
            lo += 1
        acc_re = 0.0
        acc_im = 0.0
        k = lo
        while k < n and xs[k] <= centre + reach:
            d = xs[k] - centre
            g = math.exp(-2.0 * d * d * inv_w2)
            acc_re += re[k] * g
            acc_im += im[k] * g
            k += 1
        out[j] = complex(acc_re, acc_im)
    return out


def beam_field(beam: ScattererBeam, speed_kmh: float, n_steps: int, step_s: float, *,
               seed: int = 0, task: str | int = 0) -> np.ndarray:
    """E(j dt) for j < n_steps without carrier noise (module docstring); mean |E|^2 = 1."""
    v = check_speed_kmh(speed_kmh) / 3.6
    w = beam.radius_m
    reach = _REACH_RADII * w
    length = v * step_s * max(n_steps - 1, 0)
    density = beam.scatterers_per_spot / (math.pi * w * w)  # per m^2
    area = (length + 2 * reach) * 2 * reach
    rng = generator(seed, "scatterers", task, "surface")
    count = int(rng.poisson(density * area))
    xs = rng.uniform(-reach, length + reach, count)
    ys = rng.uniform(-reach, reach, count)
    phase = rng.uniform(0.0, 2.0 * math.pi, count)
    order = np.argsort(xs, kind="stable")
    xs, ys, phase = xs[order], ys[order], phase[order]
    weight_y = np.exp(-2.0 * ys * ys / (w * w))
    field = _beam_field(xs, weight_y, phase, v * step_s, n_steps, 1.0 / (w * w), reach)
    # <|E|^2> = density * integral of exp(-4 r^2 / w^2) = density * pi w^2 / 4
    return field / math.sqrt(density * math.pi * w * w / 4.0)


def simulate_scatterer_noise(beam: ScattererBeam, speed_kmh: float, n_samples: int,
                             fs_hz: float, *, seed: int = 0, task: str | int = 0
                             ) -> ScattererField:
    """Speckle noise of the scatterer model at fs: n_samples Doppler velocities [m/s]."""
    fs = check_positive("fs_hz", fs_hz)
    if not (isinstance(n_samples, int | np.integer) and n_samples >= 1):
        raise InvalidParameterError(f"n_samples must be an integer >= 1, got {n_samples!r}")
    m = beam.oversampling
    dt = 1.0 / (fs * m)
    n_steps = int(n_samples) * m + 1
    field = beam_field(beam, speed_kmh, n_steps, dt, seed=seed, task=task)
    rng = generator(seed, "scatterers", task, "carrier")
    sigma = math.sqrt(0.5 * 10.0 ** (-beam.carrier_snr_db / 10.0))
    field = field + sigma * (rng.standard_normal(n_steps) + 1j * rng.standard_normal(n_steps))
    # unwrapped phase increments between steps, summed over each output sample
    dtheta = np.angle(field[1:] * np.conj(field[:-1]))
    per_sample = dtheta.reshape(int(n_samples), m).sum(axis=1)
    noise = beam.wavelength_m / (4.0 * math.pi) * per_sample * fs
    intensity = (np.abs(field[1:]) ** 2).reshape(int(n_samples), m).mean(axis=1)
    field.setflags(write=False)
    return ScattererField(field, dt, noise, intensity < beam.dropout_fraction)


def scatterer_ldv_noise(beam: ScattererBeam, speed_kmh: float, n_samples: int, fs_hz: float,
                        *, seed: int = 0, task: str | int = 0) -> np.ndarray:
    """The noise a vibrometer reports: :func:`simulate_scatterer_noise`, NaN at dropouts [m/s]."""
    out = simulate_scatterer_noise(beam, speed_kmh, n_samples, fs_hz, seed=seed, task=task)
    return np.where(out.dropout, np.nan, out.noise_m_s)
