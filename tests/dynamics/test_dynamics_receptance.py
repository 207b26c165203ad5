"""Track receptance against independent references (tests/dynamics/_track_references.py).

- the continuous two-layer Euler-Bernoulli track (textbook closed form: a beam on
  a pad layer, a distributed sleeper mass and a ballast layer, all smeared over d_s);
- an infinite discretely supported Euler-Bernoulli rail, approximated by a long
  rail of exact beam elements (the dynamic stiffness of a beam segment, no modal
  expansion) with the supports' exact dynamic stiffness at every sleeper. Its
  ends are hundreds of bays away, so their reflections are damped out.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _track_references import beam_element, continuous_receptance, discrete_rail_receptance

from railldv.config import load_config
from railldv.dynamics.convergence import pinned_pinned_frequency_hz
from railldv.dynamics.receptance import track_receptance
from railldv.errors import InvalidParameterError


def long_track(preset, n_sleepers):
    return load_config(preset, {"track.support_scatter": 0.0, "track.n_sleepers": n_sleepers,
                                "rail.n_modes": 3 * n_sleepers})


def test_reference_beam_element_is_the_static_element_at_low_frequency():
    ei, m, el = 1e4, 3.5, 0.06
    static = ei / el**3 * np.array([
        [12, 6 * el, -12, 6 * el], [6 * el, 4 * el**2, -6 * el, 2 * el**2],
        [-12, -6 * el, 12, -6 * el], [6 * el, 2 * el**2, -6 * el, 4 * el**2]])
    np.testing.assert_allclose(beam_element(ei, m, el, 2 * np.pi * 0.5), static, rtol=1e-5,
                               atol=1e-6 * np.abs(static).max())


def test_pinned_pinned_frequency_is_the_free_span_mode():
    cfg = load_config("vtrack")
    ds = cfg.track.sleeper_spacing_m
    expected = math.pi / (2 * ds**2) * math.sqrt(
        cfg.rail.bending_stiffness_n_m2 / cfg.rail.mass_per_length_kg_per_m)
    assert pinned_pinned_frequency_hz(cfg.rail, cfg.track) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(5408, rel=1e-3)


# The discretely supported rail departs from the smeared (continuous) one once the
# bending wavelength nears a few sleeper bays: on vtrack (stiff pads over light
# sleepers) by 2 % at 0.17 f_pp, on ballasted not within 0.35 f_pp.
@pytest.mark.parametrize(("preset", "band_fraction"), [("vtrack", 0.15), ("ballasted", 0.3)])
def test_point_receptance_matches_continuous_two_layer_track(preset, band_fraction):
    cfg = long_track(preset, 101)  # the reflections of its far ends stay below 0.5 %
    f_pp = pinned_pinned_frequency_hz(cfg.rail, cfg.track)
    f = np.linspace(20.0, band_fraction * f_pp, 40)
    ds = cfg.track.sleeper_spacing_m
    on_sleeper = (50 + 0.5) * ds
    model = track_receptance(cfg, f, on_sleeper).receptance_m_per_n[:, 0]
    closed = continuous_receptance(cfg, f)
    np.testing.assert_array_less(np.abs(np.abs(model) / np.abs(closed) - 1), 0.02)
    # the phase too (the resonance sets the phase lag through 90 degrees)
    np.testing.assert_array_less(np.abs(np.angle(model / closed)), 0.03)


@pytest.mark.parametrize(("preset", "n_sleepers"), [("vtrack", 51), ("ballasted", 101)])
def test_receptance_matches_infinite_discrete_rail(preset, n_sleepers):
    cfg = long_track(preset, n_sleepers)
    f_pp = pinned_pinned_frequency_hz(cfg.rail, cfg.track)
    f = np.geomspace(50.0, 0.9 * f_pp, 50)
    ds = cfg.track.sleeper_spacing_m
    mid = n_sleepers // 2
    sleeper, mid_bay = (mid + 0.5) * ds, mid * ds
    reference = discrete_rail_receptance(cfg, f, 301, 0, [0, -1])
    on = track_receptance(cfg, f, sleeper, response_x_m=[sleeper, mid_bay]).receptance_m_per_n
    np.testing.assert_array_less(np.abs(20 * np.log10(np.abs(on / reference))), 0.5)
    point_mid = track_receptance(cfg, f, mid_bay).receptance_m_per_n[:, 0]
    ref_mid = discrete_rail_receptance(cfg, f, 301, -1, [-1])[:, 0]
    np.testing.assert_array_less(np.abs(20 * np.log10(np.abs(point_mid / ref_mid))), 0.5)


def test_pinned_pinned_peak_of_the_mid_bay_receptance():
    cfg = long_track("vtrack", 51)
    f_pp = pinned_pinned_frequency_hz(cfg.rail, cfg.track)
    f = f_pp * np.linspace(0.9, 1.1, 201)
    mid_bay = 25 * cfg.track.sleeper_spacing_m
    h = np.abs(track_receptance(cfg, f, mid_bay).receptance_m_per_n[:, 0])
    peak = f[np.argmax(h)]
    assert peak == pytest.approx(f_pp, rel=0.01)
    ref = np.abs(discrete_rail_receptance(cfg, f, 301, -1, [-1])[:, 0])
    assert peak == pytest.approx(f[np.argmax(ref)], rel=0.01)


def test_transfer_receptance_is_reciprocal_and_seeded_supports_change_it():
    cfg = load_config("vtrack")
    f = np.array([100.0, 700.0, 2500.0])
    a, b = 3.5 * 0.1258, 7.0 * 0.1258
    h_ab = track_receptance(cfg, f, a, response_x_m=[b], seed=3).receptance_m_per_n
    h_ba = track_receptance(cfg, f, b, response_x_m=[a], seed=3).receptance_m_per_n
    np.testing.assert_allclose(h_ab, h_ba, rtol=1e-9)
    nominal = track_receptance(cfg, f, a, response_x_m=[b]).receptance_m_per_n
    assert np.abs(nominal / h_ab - 1).max() > 1e-3


def test_static_limit_is_the_model_static_deflection():
    from railldv.dynamics.model import Supports, assemble_track

    cfg = load_config("vtrack", {"track.support_scatter": 0.0})
    x0 = 10.3 * cfg.track.sleeper_spacing_m
    track = assemble_track(cfg.rail, cfg.track, Supports.nominal(cfg.track))
    static = track.shapes(np.array([x0]))[0] @ track.static_deflection(1.0, x0)[: track.n_modes]
    h0 = track_receptance(cfg, [0.0], x0).receptance_m_per_n[0, 0]
    assert h0.real == pytest.approx(static, rel=1e-10)
    assert h0.imag == 0.0


@pytest.mark.parametrize(("args", "message"), [
    (([100.0], -0.1), "inside the rail"),
    (([100.0], [0.5, 0.6]), "one rail position"),
    (([-1.0], 0.5), "frequencies >= 0"),
    (([float("nan")], 0.5), "frequencies >= 0"),
])
def test_bad_input_is_refused(args, message):
    with pytest.raises(InvalidParameterError, match=message):
        track_receptance(load_config("vtrack"), *args)
