"""Band levels and spectral centroid of the per-sleeper spectra (the condition features)."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.processing.spectrum import feature_band_edges_hz, spectral_features


def test_flat_spectrum_levels_and_centroid_are_closed_forms():
    f = np.linspace(0, 600, 6001)
    amp = np.full((2, f.size), 1e-3)
    amp[1] *= 10
    edges = feature_band_edges_hz(80.0, 300.0, 4)
    levels, centroid = spectral_features(f, amp, edges)
    np.testing.assert_allclose(levels[0], 20 * np.log10(1e-3), atol=1e-9)
    np.testing.assert_allclose(levels[1] - levels[0], 20.0, atol=1e-9)
    assert centroid[0] == pytest.approx((80 + 300) / 2, abs=0.1)  # mean of a flat band


def test_a_single_peak_is_its_own_centroid_and_lifts_only_its_band():
    f = np.linspace(0, 600, 6001)
    amp = np.full((1, f.size), 1e-6)
    amp[0, np.argmin(np.abs(f - 200.0))] = 1.0
    edges = feature_band_edges_hz(80.0, 300.0, 4)
    levels, centroid = spectral_features(f, amp, edges)
    assert centroid[0] == pytest.approx(200.0, abs=0.01)
    band = np.searchsorted(edges, 200.0) - 1
    assert np.argmax(levels[0]) == band
    assert np.all(np.delete(levels[0], band) < -100)


def test_band_edges_are_log_spaced_and_a_low_pass_starts_at_a_sixteenth():
    edges = feature_band_edges_hz(80.0, 320.0, 2)
    np.testing.assert_allclose(edges, [80.0, 160.0, 320.0])
    assert feature_band_edges_hz(0.0, 2000.0, 4)[0] == pytest.approx(125.0)
