"""Clock synchronisation: offset and drift recovered from references with timing jitter."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from railldv.errors import InputSignalError
from railldv.processing import SyncWarning, synchronise
from railldv.rng import generator

OFFSET_S = 12.3456
DRIFT = 80e-6  # 80 ppm: a cheap crystal clock
JITTER_S = 0.3e-3  # reference-object timing error in each clock (one video frame ~ 0.3-30 ms)


def _references(n, duration_s, seed, jitter_s=JITTER_S):
    rng = generator(seed, "sync-test")
    cam = np.sort(rng.uniform(0.0, duration_s, n))
    ldv = OFFSET_S + (1 + DRIFT) * cam + jitter_s * rng.standard_normal(n)
    return cam, ldv


@pytest.mark.parametrize("seed", range(5))
def test_offset_and_drift_recovered_within_1_ms(seed):
    duration_s = 3600.0  # an hour: drift alone moves the clocks 288 ms apart
    cam, ldv = _references(12, duration_s, seed)
    sync = synchronise(cam, ldv, tolerance_s=5 * JITTER_S)
    assert sync.method == "offset+drift"
    assert abs(sync.offset_s - OFFSET_S) < 1e-3
    # Drift error expressed as time: the largest mapping error it causes over the run.
    assert abs(sync.drift - DRIFT) * duration_s < 1e-3
    t = np.linspace(0, duration_s, 1001)
    truth = OFFSET_S + (1 + DRIFT) * t
    assert np.max(np.abs(sync.camera_to_ldv(t) - truth)) < 1e-3
    assert sync.rms_residual_s == pytest.approx(JITTER_S, rel=0.6)
    assert not sync.exceeds_tolerance
    np.testing.assert_allclose(sync.ldv_to_camera(sync.camera_to_ldv(t)), t, atol=1e-9)


def test_exact_references_give_exact_fit():
    cam = np.array([1.0, 50.0, 200.0, 410.0])
    sync = synchronise(cam, OFFSET_S + (1 + DRIFT) * cam)
    assert sync.offset_s == pytest.approx(OFFSET_S, abs=1e-9)
    assert sync.drift == pytest.approx(DRIFT, abs=1e-12)
    assert sync.max_abs_residual_s < 1e-9


def test_two_references_use_the_papers_mean_offset():
    cam = np.array([10.0, 40.0])
    ldv = cam + np.array([0.500, 0.503])
    sync = synchronise(cam, ldv)
    assert sync.method == "mean-offset" and sync.drift == 0.0
    assert sync.offset_s == pytest.approx(0.5015)  # the average of the two alignments
    np.testing.assert_allclose(sync.residuals_s, [-0.0015, 0.0015], atol=1e-12)
    with pytest.raises(InputSignalError, match="at least 3 reference objects"):
        synchronise(cam, ldv, fit_drift=True)
    # Forced to the mean offset, 80 ppm of drift over 100 s shows up in the residuals.
    with pytest.warns(SyncWarning):
        many = synchronise(*_references(6, 100.0, 0), fit_drift=False)
    assert many.method == "mean-offset"


def test_warning_and_flag_above_tolerance():
    cam, ldv = _references(8, 600.0, 3)
    ldv = ldv.copy()
    ldv[4] += 0.040  # one reference mis-identified by 40 ms
    with pytest.warns(SyncWarning, match=r"reference 4 is \+3\d\.\d+ ms from the offset\+drift"):
        sync = synchronise(cam, ldv, tolerance_s=2e-3)
    assert sync.exceeds_tolerance
    assert sync.max_abs_residual_s > 0.03
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        clean = synchronise(*_references(8, 600.0, 3), tolerance_s=2e-3)
    assert not clean.exceeds_tolerance


@pytest.mark.parametrize(("cam", "ldv", "message"), [
    ([1.0], [2.0], "at least 2 reference objects"),
    ([], [], "at least 2 reference objects"),
    ([1.0, 2.0], [1.0, 2.0, 3.0], "2 camera reference times but 3 LDV"),
    ([1.0, np.nan], [1.0, 2.0], "camera reference times contain NaN"),
    ([1.0, 2.0], [2.0, 1.0], "LDV reference times must increase"),
])
def test_bad_references_are_clear_errors(cam, ldv, message):
    with pytest.raises(InputSignalError, match=message):
        synchronise(np.asarray(cam, float), np.asarray(ldv, float))


@settings(max_examples=50, deadline=None)
@given(offset=st.floats(-100, 100), drift=st.floats(-1e-3, 1e-3),
       n=st.integers(3, 30), seed=st.integers(0, 10_000))
def test_noise_free_fit_is_exact_for_any_clocks(offset, drift, n, seed):
    cam = np.sort(generator(seed, "sync-prop").uniform(0, 1000, n)) + np.arange(n)
    sync = synchronise(cam, offset + (1 + drift) * cam)
    assert sync.offset_s == pytest.approx(offset, abs=1e-7)
    assert sync.drift == pytest.approx(drift, abs=1e-10)
