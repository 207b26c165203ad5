"""The scatterer speckle model against the closed forms of fully developed speckle.

With many independent scatterers under the beam the detected field is circular complex
Gaussian: |E|^2 is exponential with mean 1 (the model's normalisation), and the field's
autocorrelation is exp(-(v tau)^2 / w^2) for the squared Gaussian weight exp(-2 r^2 / w^2),
w = d / 2 (Goodman, Speckle Phenomena in Optics, ch. 3-4). A weight of the wrong width,
a speed unit slip or a wrong normalisation moves these.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from railldv.errors import InvalidParameterError
from railldv.speckle.scatterers import (
    ScattererBeam,
    beam_field,
    scatterer_ldv_noise,
    simulate_scatterer_noise,
)


def _autocorrelation(field: np.ndarray, lag: int) -> float:
    return float(np.abs(np.mean(field[lag:] * np.conj(field[: field.size - lag])))
                 / np.mean(np.abs(field) ** 2))


def test_intensity_is_exponential_with_unit_mean():
    beam = ScattererBeam(scatterers_per_spot=40.0)
    # steps 5 decorrelation times apart (correlation e^-25): independent intensities
    tau = beam.correlation_time_s(10.0)
    field = beam_field(beam, 10.0, 3000, 5 * tau, seed=1)
    intensity = np.abs(field) ** 2
    assert intensity.mean() == pytest.approx(1.0, abs=0.06)  # 3000 draws: 1.8 % std
    for a in (0.1, 0.5, 1.0, 2.0):
        assert np.mean(intensity < a) == pytest.approx(1 - math.exp(-a), abs=0.03)
    # circular: the phase is uniform
    phase = np.angle(field)
    assert abs(np.mean(np.exp(1j * phase))) < 0.05


@pytest.mark.parametrize(("spot_m", "speed_kmh"), [(0.19e-3, 4.0), (0.38e-3, 4.0),
                                                   (0.19e-3, 12.0)])
def test_field_decorrelates_over_the_beam_radius(spot_m, speed_kmh):
    beam = ScattererBeam(spot_diameter_m=spot_m, scatterers_per_spot=40.0)
    tau = beam.correlation_time_s(speed_kmh)
    assert tau == pytest.approx(0.5 * spot_m / (speed_kmh / 3.6))
    step = tau / 20
    field = beam_field(beam, speed_kmh, 100_000, step, seed=2)  # 5 000 decorrelation times
    for k, expected in ((10, math.exp(-0.25)), (20, math.exp(-1.0)), (40, math.exp(-4.0))):
        assert _autocorrelation(field, k) == pytest.approx(expected, abs=0.03)


def test_noise_is_the_mean_doppler_velocity_of_the_unwrapped_phase():
    """sum_k xi_k / fs = lambda / (4 pi) (theta(end) - theta(start)), phase unwrapped on the
    internal steps: the integrate-and-dump front end conserves the phase."""
    beam = ScattererBeam(oversampling=8)
    fs = 100e3
    out = simulate_scatterer_noise(beam, 8.0, 2000, fs, seed=3)
    theta = np.unwrap(np.angle(out.field))
    total = beam.wavelength_m / (4 * math.pi) * (theta[-1] - theta[0])
    assert np.sum(out.noise_m_s) / fs == pytest.approx(total, rel=1e-9)
    # the phase wanders: noise of the order lambda / (4 pi) per decorrelation time
    scale = beam.wavelength_m / (4 * math.pi) / beam.correlation_time_s(8.0)
    assert 0.1 * scale < np.median(np.abs(out.noise_m_s)) < 10 * scale


def test_dropouts_where_the_intensity_fades():
    beam = ScattererBeam(dropout_fraction=0.05, oversampling=4)
    out = simulate_scatterer_noise(beam, 2.0, 20000, 100e3, seed=4)
    # sample means of an exponential intensity over a fraction of a decorrelation time:
    # about the exponential's 5 % quantile share
    assert 0.02 < out.dropout.mean() < 0.08
    noise = scatterer_ldv_noise(beam, 2.0, 20000, 100e3, seed=4)
    assert np.array_equal(np.isnan(noise), out.dropout)
    assert np.array_equal(noise[~out.dropout], out.noise_m_s[~out.dropout])


def test_streams_are_keyed_by_seed_and_task():
    beam = ScattererBeam()
    a = simulate_scatterer_noise(beam, 8.0, 500, 100e3, seed=5, task=1).noise_m_s
    b = simulate_scatterer_noise(beam, 8.0, 500, 100e3, seed=5, task=1).noise_m_s
    c = simulate_scatterer_noise(beam, 8.0, 500, 100e3, seed=5, task=2).noise_m_s
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize("kwargs", [{"spot_diameter_m": 0.0}, {"oversampling": 0},
                                    {"dropout_fraction": 1.0}, {"carrier_snr_db": math.inf}])
def test_bad_settings_are_refused(kwargs):
    with pytest.raises(InvalidParameterError):
        ScattererBeam(**kwargs)
