"""Position uncertainty of the sleeper centres and the adaptive weight width."""

from __future__ import annotations

import numpy as np
import pytest
import statsmodels.api as sm

from railldv.errors import InputSignalError
from railldv.processing.segmentation import gaussian_sigma_m, plan_segments
from railldv.processing.sync import synchronise
from railldv.processing.uncertainty import (
    adaptive_sigma_m,
    camera_jitter_s,
    centre_position_sigma_m,
    fuse_centre_times,
    sequence_outliers,
    sync_time_sigma_s,
    window_margin_m,
)
from railldv.rng import generator
from railldv.synthetic.parts import passage


@pytest.mark.parametrize("jitter_s", [2e-4, 1e-3, 4e-3])
def test_camera_jitter_is_recovered_from_the_sleeper_times(jitter_s):
    # 5 -> 30 -> 5 km/h over 400 sleepers: the smooth passage must not read as jitter.
    run = passage(5.0, 30.0, 400, 0.6)
    clean = run.time_at(np.arange(400) * 0.6)
    assert camera_jitter_s(clean) < 1e-5
    noisy = clean + jitter_s * generator(3, "jitter-test").standard_normal(400)
    assert camera_jitter_s(noisy) == pytest.approx(jitter_s, rel=0.15)


def test_a_missed_sleeper_does_not_inflate_the_jitter():
    t = np.arange(300) * 0.1 + 3e-4 * generator(4, "miss").standard_normal(300)
    missed = np.delete(t, 150)  # one interval doubles: a step in the sequence
    assert camera_jitter_s(missed) == pytest.approx(camera_jitter_s(t), rel=0.1)


def test_clock_map_error_is_the_least_squares_prediction_error():
    rng = generator(7, "sync-sigma")
    cam = np.array([1.0, 9.0, 20.0, 33.0, 41.0, 60.0])
    ldv = 0.3 + (1 + 2e-4) * cam + 1e-3 * rng.standard_normal(cam.size)
    sync = synchronise(cam, ldv, tolerance_s=1.0)
    at = np.array([0.0, 25.0, 70.0])
    got = sync_time_sigma_s(cam, sync.residuals_s, at, drift_fitted=True)
    # Independent reference: statsmodels' standard error of the fitted mean.
    fit = sm.OLS(ldv - cam, sm.add_constant(cam)).fit()
    expected = fit.get_prediction(sm.add_constant(at)).se_mean
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    # Mean offset: the standard error of a mean, s / sqrt(r).
    mean = synchronise(cam, ldv, fit_drift=False, tolerance_s=1.0)
    s = np.std(mean.residuals_s, ddof=1)
    np.testing.assert_allclose(
        sync_time_sigma_s(cam, mean.residuals_s, at, drift_fitted=False), s / np.sqrt(6))
    # No degree of freedom left: unknown, taken as 0.
    assert np.all(sync_time_sigma_s(cam[:2], np.zeros(2), at, drift_fitted=True) == 0)


def test_position_uncertainty_adds_the_variances_and_scales_with_speed():
    got = centre_position_sigma_m(np.array([2.0, 8.0]), np.array([3e-3, 3e-3]), 4e-3)
    np.testing.assert_allclose(got, [2.0 * 5e-3, 8.0 * 5e-3])


def test_adaptive_width_tends_to_the_centre_and_to_the_paper():
    paper = gaussian_sigma_m(0.6)
    small, large = adaptive_sigma_m(np.array([1e-4, 1e3]), paper)
    assert small == pytest.approx(1e-4, rel=1e-6)
    assert large == pytest.approx(paper, rel=1e-6)
    assert adaptive_sigma_m(np.array([0.01]), paper, factor=2.0)[0] == pytest.approx(
        0.02 * paper / np.hypot(0.02, paper))


def test_window_margin_is_the_scaled_uncertainty():
    np.testing.assert_allclose(window_margin_m(np.array([0.0, 0.004, 0.02]), 1.5),
                               [0.0, 0.006, 0.03])
    np.testing.assert_array_equal(window_margin_m(np.array([0.01]), 0.0), [0.0])
    with pytest.raises(InputSignalError, match="factor"):
        window_margin_m(np.array([0.01]), -1.0)
    with pytest.raises(InputSignalError, match="finite"):
        window_margin_m(np.array([np.nan]))


def test_narrow_weights_cut_fewer_segments_and_are_not_an_edge():
    centres = np.array([0.05, 1.0, 2.0])  # the first sleeper's outer segments lie before 0 s
    speeds = np.full(3, 5.0)
    kw = dict(fs_hz=10_000.0, n_samples=30_000, sleeper_width_m=0.22, sleeper_spacing_m=0.6,
              min_samples=16)
    narrow = plan_segments(centres, speeds, weight_sigma_m=np.array([0.04, 0.0, 0.08]),
                           min_relative_weight=0.01, **kw)
    # Offsets are k 0.12 m. sigma 0.04 m: +-0.12 m weighs exp(-4.5) = 1.1 % of the centre
    # (cut), +-0.24 m nothing; sigma 0.08 m reaches +-0.24 m.
    np.testing.assert_array_equal(narrow.valid.sum(axis=1), [3, 1, 5])
    np.testing.assert_allclose(narrow.weights[1], np.eye(9)[4])
    w = np.exp(-0.5 * (np.array([-0.12, 0.0, 0.12]) / 0.04) ** 2)
    np.testing.assert_allclose(narrow.weights[0, 3:6], w / w.sum())
    assert not narrow.truncated.any()  # the segments not wanted are not missing
    paper = plan_segments(centres, speeds, **kw)
    assert paper.truncated[0] and paper.valid[0].sum() < 9
    np.testing.assert_allclose(paper.weight_sigma_m, gaussian_sigma_m(0.6))


def test_fused_centre_is_the_inverse_variance_combination():
    camera, ldv = np.array([10.0, 20.0]), np.array([10.003, 19.999])
    s_c, s_l = np.array([4e-3, 1e-3]), 1e-3
    got = fuse_centre_times(camera, s_c, ldv, s_l)
    w_c, w_l = 1 / s_c ** 2, 1 / s_l ** 2
    np.testing.assert_allclose(got.centre_times_s, (camera * w_c + ldv * w_l) / (w_c + w_l),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.sigma_s, (w_c + w_l) ** -0.5)
    assert got.fused.all()
    # equal precision: the midpoint, sigma / sqrt(2)
    assert got.centre_times_s[1] == pytest.approx(19.9995, abs=1e-12)
    assert got.sigma_s[1] == pytest.approx(1e-3 / np.sqrt(2))


def test_fused_centre_errors_have_the_variance_it_reports():
    # Monte Carlo: camera jitter 4 ms, LDV 0.7 ms. Weighting by sigma instead of the
    # variance (or moving the wrong way) gives an error sd far from the reported one.
    rng = generator(21, "fusion")
    truth = np.arange(20_000) * 0.1
    s_c, s_l = 4e-3, 0.7e-3
    camera = truth + s_c * rng.standard_normal(truth.size)
    ldv = truth + s_l * rng.standard_normal(truth.size)
    got = fuse_centre_times(camera, np.full(truth.size, s_c), ldv, s_l, gate=10.0)
    expected = (s_c ** -2 + s_l ** -2) ** -0.5
    np.testing.assert_allclose(got.sigma_s, expected)
    assert np.std(got.centre_times_s - truth) == pytest.approx(expected, rel=0.03)


def test_fusion_keeps_the_camera_where_the_ldv_disagrees_or_is_missing():
    camera = np.array([1.0, 2.0, 3.0, 4.0])
    ldv = np.array([1.0 + 2.9 * 5e-3, 2.0 + 3.1 * 5e-3, np.nan, 4.001])
    got = fuse_centre_times(camera, np.array([3e-3, 3e-3, 3e-3, 0.0]), ldv, 4e-3)
    # sqrt(3^2 + 4^2) = 5 ms: 2.9 sigma is fused, 3.1 sigma is not; NaN is not;
    # an exact camera centre (sigma 0) does not move
    np.testing.assert_array_equal(got.fused, [True, False, False, True])
    np.testing.assert_array_equal(got.centre_times_s[1:], camera[1:])
    np.testing.assert_allclose(got.sigma_s[1:], [3e-3, 3e-3, 0.0])
    with pytest.raises(InputSignalError, match="finite"):
        fuse_centre_times(camera, np.full(4, -1e-3), ldv, 1e-3)
    with pytest.raises(InputSignalError, match="equal"):
        fuse_centre_times(camera, np.full(3, 1e-3), ldv, 1e-3)


def test_a_slipped_detection_is_an_outlier_of_its_sequence():
    # a smooth accelerating passage with 0.5 ms of jitter: no outlier but the unverifiable ends
    rng = generator(22, "sequence")
    run = passage(5.0, 30.0, 200, 0.6)
    t = run.time_at(np.arange(200) * 0.6) + 5e-4 * rng.standard_normal(200)
    out = sequence_outliers(t, 5e-4)
    np.testing.assert_array_equal(np.flatnonzero(out), [0, 1, 198, 199])
    # 6 ms off at sleeper 100: its residual is 6 ms, 3 sigma is 3 sqrt(70/36) 0.5 ms = 2.1 ms;
    # its neighbours see -4/6 of it (4 ms) and those two further 1/6 (1 ms, kept)
    t[100] += 6e-3
    np.testing.assert_array_equal(np.flatnonzero(sequence_outliers(t, 5e-4))[2:-2],
                                  [99, 100, 101])


def test_fusion_with_neighbours_drops_the_edges_of_a_rejected_run():
    camera = np.arange(8.0)
    ldv = camera + np.array([0, 0, 0, 0.1, 0, 0, 0, 0])  # sleeper 3 far outside the gate
    alone = fuse_centre_times(camera, np.full(8, 1e-3), ldv, 1e-3)
    linked = fuse_centre_times(camera, np.full(8, 1e-3), ldv, 1e-3, with_neighbours=True)
    np.testing.assert_array_equal(np.flatnonzero(~alone.fused), [3])
    np.testing.assert_array_equal(np.flatnonzero(~linked.fused), [2, 3, 4])
