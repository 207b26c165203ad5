"""l_C (Eq. B.6), tau_C (Eq. B.9) and the detector's advance of one speckle per tau_C."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railldv.config import load_config
from railldv.speckle import draw_pattern, simulate_speckle_diagnostics, speckle_geometry
from railldv.speckle.kernels import detector_field
from railldv.speckle.pattern import SpecklePattern


def test_speckle_size_and_correlation_time_from_table_b1(table_b1):
    values = dict(zip(table_b1["symbol"], table_b1["value"].astype(float), strict=True))
    lam, w, r = values["lambda"], values["w"], values["R"]
    l_c = lam * r / (math.pi * w)
    assert l_c == pytest.approx(7.0112e-3, rel=1e-4)
    params = load_config("vtrack").speckle
    for speed_kmh in (0.7, 2.0, 12.0, 20.0, 80.0):
        v = speed_kmh / 3.6
        g = speckle_geometry(params, speed_kmh)
        assert g.speckle_size_m == pytest.approx(l_c, rel=1e-14)
        tau = 1.0 / (v * math.sqrt(1.0 / w**2 + 1.0 / l_c**2))
        assert g.correlation_time_s == pytest.approx(tau, rel=1e-14)
        # the detector advances l_C per tau_C, one grid cell per partial transition
        assert g.detector_speed_m_s * g.correlation_time_s == pytest.approx(l_c, rel=1e-14)
        assert g.step_s * values["m"] == pytest.approx(tau, rel=1e-14)
    g = speckle_geometry(params, 2.0)
    assert (g.detector_along_cells, g.detector_across_cells) == (400, 200)  # A m x A n
    assert g.internal_rate_hz == pytest.approx(200 / g.correlation_time_s)


def test_detector_moves_one_speckle_in_m_steps():
    """Shifting the pattern by one speckle equals moving the detector by m steps."""
    params = load_config("vtrack").speckle
    g = speckle_geometry(params, 3.0)
    pattern = draw_pattern(params, g, -4, 40, seed=9)
    sums = pattern.column_sums(g.detector_across_cells, 0.0)
    m, d_m = g.grid_along, g.detector_along_cells
    shifted = SpecklePattern(
        pattern.first_column + 1, pattern.intensity, pattern.phase_rad, pattern.offsets,
        pattern.grid_across,
    )
    here = detector_field(sums, pattern.first_column, m, d_m, -300, 5000)
    there = detector_field(sums, shifted.first_column, m, d_m, -300 + m, 5000)
    np.testing.assert_allclose(there, here, rtol=1e-13, atol=1e-13 * np.abs(here).max())


def test_diagnostic_time_base_is_tau_c_over_m():
    cfg = load_config("vtrack")
    d = simulate_speckle_diagnostics(cfg, 4.0, 1e-3)
    tau = d.geometry.correlation_time_s
    assert np.all(np.diff(d.step) == 1)
    np.testing.assert_allclose(np.diff(d.time_s), tau / 200, rtol=1e-9)
    at_m = d.time_s[d.step == 200][0] - d.time_s[d.step == 0][0]
    assert at_m == pytest.approx(tau, rel=1e-12)
