"""Per-sleeper segments and Gaussian weights (Sections 4 and 5.3, Fig. 12)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from railldv.errors import InputSignalError, InvalidParameterError
from railldv.io import read_recording, write_recording
from railldv.metrics import snr_db_from_rms
from railldv.processing import (
    combine_segment_results,
    combine_weighted,
    gaussian_weights,
    iter_sleeper_segments,
    plan_centre_segments,
    plan_segments,
    segment_offsets_m,
)
from railldv.processing.segmentation import gaussian_weight_function
from railldv.recording import Channel
from railldv.rng import generator

FS_HZ = 20_000.0
SPACING_M, WIDTH_M = 0.6, 0.22  # ballasted track
SPEED_M_S = 20 / 3.6


@settings(max_examples=60, deadline=None)
@given(spacing=st.floats(0.05, 2.0), n=st.sampled_from([1, 3, 5, 9, 15, 31]),
       ratio=st.floats(1e-4, 0.05))
def test_weights_sum_to_one_and_vanish_at_neighbours(spacing, n, ratio):
    offsets = segment_offsets_m(spacing, n)
    w = gaussian_weights(offsets, spacing, ratio)
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.all(w > 0) and np.all(np.abs(offsets) < spacing)
    np.testing.assert_allclose(w, w[::-1], rtol=1e-12)  # symmetric about the centre
    assert np.argmax(w) == n // 2
    shape = gaussian_weight_function(np.array([-spacing, 0.0, spacing]), spacing, ratio)
    np.testing.assert_allclose(shape / shape[1], [ratio, 1.0, ratio], rtol=1e-9)


def test_default_weights_are_below_one_percent_at_neighbours():
    shape = gaussian_weight_function(np.array([0.0, SPACING_M, 1.5 * SPACING_M]), SPACING_M)
    assert shape[1] / shape[0] <= 0.01 + 1e-12
    assert shape[2] / shape[0] < 1e-4
    offsets = segment_offsets_m(SPACING_M)
    np.testing.assert_allclose(offsets / SPACING_M, np.arange(-4, 5) / 5)
    w = gaussian_weights(offsets, SPACING_M)
    assert w[0] / w[4] == pytest.approx(0.01 ** (0.8**2))  # outermost segment, 5.2 % of peak
    with pytest.raises(InvalidParameterError, match="odd"):
        segment_offsets_m(SPACING_M, 4)
    with pytest.raises(InvalidParameterError, match="neighbour_ratio"):
        gaussian_weights(offsets, SPACING_M, 1.5)


def _plan(centres, speeds, n_samples, **kw):
    return plan_segments(np.asarray(centres, float), np.asarray(speeds, float), fs_hz=FS_HZ,
                         n_samples=n_samples, sleeper_width_m=WIDTH_M,
                         sleeper_spacing_m=SPACING_M, **kw)


def test_segment_length_is_the_spot_crossing_time():
    speeds = np.array([5, 10, 20, 30]) / 3.6
    centres = 1.0 + np.arange(4) * 0.5
    plan = _plan(centres, speeds, int(4 * FS_HZ))
    expected = np.rint(WIDTH_M / speeds * FS_HZ)
    np.testing.assert_array_equal(plan.stop - plan.start, np.repeat(expected[:, None], 9, 1))
    np.testing.assert_allclose(plan.segment_duration_s, WIDTH_M / speeds)
    # Every segment is centred on its own time, centre + offset / v, to half a sample:
    # the centroid of its sample instants, (start + stop - 1) / 2 / fs, is the nearest.
    mid = centres[:, None] + plan.offsets_m[None, :] / speeds[:, None]
    assert np.all(np.abs((plan.start + plan.stop - 1) / 2 / FS_HZ - mid)
                  <= 0.5 / FS_HZ + 1e-12)
    np.testing.assert_allclose(plan.weights.sum(axis=1), 1.0)


# sample j at T0 + j / fs; d / v = 800 samples exactly (0.22 m at 5.5 m/s)
T0_S, V_EXACT = 0.125, 5.5


def _on_sleeper(t0_s, fs_hz, mid_s, half_s, n_samples):
    """The sample instants with the spot on the sleeper, mid - half < t < mid + half (Eq. 6,
    strict; the synthetic recordings' truth uses the same set), found by brute force on the
    time axis: (first, last + 1)."""
    t = t0_s + np.arange(n_samples) / fs_hz
    on = np.flatnonzero(np.abs(t - mid_s) < half_s)
    return int(on[0]), int(on[-1]) + 1


@pytest.mark.parametrize("frac", [0.3, 0.7, 0.05, 0.95, 0.5])
def test_windows_hold_the_samples_with_the_spot_on_the_sleeper(frac):
    """A centre at a known sub-sample time t0 + (k + frac) / fs: exact indices, no tolerance."""
    k = np.array([30_000, 31_234, 40_001])
    centres = T0_S + (k + frac) / FS_HZ
    n_samples = 60_000
    plan = _plan(centres, [V_EXACT] * 3, n_samples, t0_s=T0_S)
    assert np.all(plan.stop - plan.start == 800) and plan.valid.all()
    half = WIDTH_M / V_EXACT / 2
    for i, c in enumerate(centres):
        for m, offset in enumerate(plan.offsets_m):
            expected = _on_sleeper(T0_S, FS_HZ, c + offset / V_EXACT, half, n_samples)
            assert (plan.start[i, m], plan.stop[i, m]) == expected, (i, m)
    # the centre segment by hand: entry at k + frac - 400 samples, exit at k + frac + 400;
    # the first instant after the entry is k - 399 for every frac in (0, 1)
    np.testing.assert_array_equal(plan.start[:, 4], k - 399)
    np.testing.assert_array_equal(plan.stop[:, 4], k + 401)
    # the centre-only cut (Section 4) is the same window as the centre offset
    centre = plan_centre_segments(centres, [V_EXACT] * 3, fs_hz=FS_HZ, n_samples=n_samples,
                                  sleeper_width_m=WIDTH_M, sleeper_spacing_m=SPACING_M,
                                  t0_s=T0_S)
    np.testing.assert_array_equal(centre.start[:, 0], plan.start[:, 4])
    np.testing.assert_array_equal(centre.stop[:, 0], plan.stop[:, 4])


@pytest.mark.parametrize(("margin_m", "kept"), [(0.011, 720), (0.1, 400)])
def test_a_margin_shortens_the_window_at_both_ends(margin_m, kept):
    """(d - 2 m) / v = 720 samples for m = 11 mm; m = 100 mm is capped at d / 4 (400)."""
    centres = T0_S + (np.array([30_000, 31_234]) + 0.3) / FS_HZ
    plan = _plan(centres, [V_EXACT] * 2, 60_000, t0_s=T0_S, window_margin_m=margin_m)
    assert np.all(plan.stop - plan.start == kept)
    half = WIDTH_M / V_EXACT / 2 - min(margin_m, WIDTH_M / 4) / V_EXACT
    for i, c in enumerate(centres):
        for m, offset in enumerate(plan.offsets_m):
            assert (plan.start[i, m], plan.stop[i, m]) == _on_sleeper(
                T0_S, FS_HZ, c + offset / V_EXACT, half, 60_000)
    np.testing.assert_allclose(plan.segment_duration_s, kept / FS_HZ)
    with pytest.raises(InputSignalError, match="window_margin_m"):
        _plan(centres, [V_EXACT] * 2, 60_000, window_margin_m=-0.01)


@settings(max_examples=60, deadline=None)
@given(error_m=st.floats(-0.03, 0.03), speed=st.floats(1.0, 9.0), frac=st.floats(0, 1))
def test_a_window_with_the_margin_stays_on_the_sleeper(error_m, speed, frac):
    """A centre estimated error_m off the true one, a margin of |error_m| (plus the half
    sample of rounding): every sample instant of the window has the spot on the sleeper."""
    true_centre = T0_S + (20_000 + frac) / FS_HZ
    margin = abs(error_m) + speed / FS_HZ
    plan = _plan([true_centre + error_m / speed], [speed], 60_000, t0_s=T0_S,
                 window_margin_m=margin, n_offsets=1)
    t = T0_S + np.arange(plan.start[0, 0], plan.stop[0, 0]) / FS_HZ
    assert np.all(np.abs(t - true_centre) * speed < WIDTH_M / 2)
    # and it keeps the whole sleeper but the two margins and its rounding
    assert (plan.stop[0, 0] - plan.start[0, 0]) / FS_HZ * speed > WIDTH_M - 2 * margin - (
        2 * speed / FS_HZ)


def test_centre_only_variant():
    plan = plan_centre_segments([1.0, 2.0], [5.0, 6.0], fs_hz=FS_HZ, n_samples=60_000,
                                sleeper_width_m=WIDTH_M, sleeper_spacing_m=SPACING_M)
    assert plan.weights.shape == (2, 1)
    np.testing.assert_array_equal(plan.weights, 1.0)
    np.testing.assert_array_equal(plan.stop[:, 0] - plan.start[:, 0],
                                  np.rint(WIDTH_M / np.array([5.0, 6.0]) * FS_HZ))


def test_segments_outside_the_record_are_dropped_and_weights_renormalised():
    n_samples = int(2.0 * FS_HZ)
    plan = _plan([0.05, 1.0, 1.95], [SPEED_M_S] * 3, n_samples)
    assert plan.valid[1].all() and not plan.truncated[1]
    # Offset k starts at 0.05 s + k (0.12 m / v) - (0.22 m / v) / 2: k >= -1 is inside.
    assert plan.valid[0].tolist() == [False] * 3 + [True] * 6
    assert plan.truncated[0] and plan.truncated[2]
    np.testing.assert_allclose(plan.weights.sum(axis=1), 1.0)
    full = gaussian_weights(plan.offsets_m, SPACING_M)
    kept = plan.valid[0]
    np.testing.assert_allclose(plan.weights[0, kept], full[kept] / full[kept].sum())
    assert (plan.start[plan.valid] >= 0).all() and (plan.stop[plan.valid] <= n_samples).all()
    slow = _plan([1.0], [200 / 3.6], n_samples, min_samples=100)  # 0.22 m at 200 km/h: 79
    assert slow.short[0] and not slow.valid.any() and slow.weights.sum() == 0
    with pytest.raises(InputSignalError, match="speeds finite and > 0"):
        _plan([1.0], [0.0], n_samples)


def _signal(seed=0, burst_at_s=None, burst_mm_s=5.0):
    """Sleeper vibration (150 Hz, 1 mm/s) + speckle-like noise (0.2 mm/s) [m/s]."""
    t = np.arange(int(2.0 * FS_HZ)) / FS_HZ
    vibration = 1e-3 * np.sin(2 * np.pi * 150 * t)
    noise = 0.2e-3 * generator(seed, "segment-noise").standard_normal(len(t))
    if burst_at_s is not None:  # 5 ms of alternating spikes
        burst = np.abs(t - burst_at_s) < 2.5e-3
        noise[burst] += burst_mm_s * 1e-3 * np.where(np.arange(burst.sum()) % 2, 1, -1)
    return vibration, noise


def _per_segment(plan, vibration, noise):
    """Oracle separation: RMS of the known vibration and noise in each segment."""
    rms = lambda x: np.sqrt(np.mean(x**2))  # noqa: E731
    vib, noi = (np.full(plan.valid.shape, np.nan) for _ in range(2))
    v_ch, n_ch = Channel(vibration, FS_HZ, "m/s"), Channel(noise, FS_HZ, "m/s")
    for i in range(plan.n_sleepers):
        for (k, _, v), (_, _, n) in zip(iter_sleeper_segments(v_ch, plan, i),
                                        iter_sleeper_segments(n_ch, plan, i), strict=True):
            vib[i, k], noi[i, k] = rms(v), rms(n)
    return vib, noi


@pytest.mark.parametrize(("burst_mm_s", "max_noise_change"), [(1.0, 0.02), (5.0, 0.12)])
def test_off_centre_spike_burst_barely_moves_the_sleeper_result(burst_mm_s, max_noise_change):
    centre_s = 1.0
    plan = _plan([centre_s], [SPEED_M_S], int(2.0 * FS_HZ))
    # Burst 0.55 m past the centre (near the next sleeper): only the outermost segment sees it.
    burst_s = centre_s + 0.55 / SPEED_M_S
    clean = _per_segment(plan, *_signal())
    dirty = _per_segment(plan, *_signal(burst_at_s=burst_s, burst_mm_s=burst_mm_s))
    hit = np.flatnonzero(np.abs(dirty[1][0] - clean[1][0]) > 1e-9)
    assert hit.tolist() == [8]
    seg_change = dirty[1][0, 8] / clean[1][0, 8] - 1
    seg_snr_drop = snr_db_from_rms(*clean)[0, 8] - snr_db_from_rms(*dirty)[0, 8]
    assert seg_change > 0.9 and seg_snr_drop > 5  # the affected segment itself is ruined
    base = combine_segment_results(plan.weights, *clean)
    spiky = combine_segment_results(plan.weights, *dirty)
    assert spiky.rms_vibration[0] == base.rms_vibration[0]
    noise_change = spiky.rms_noise[0] / base.rms_noise[0] - 1
    snr_change_db = base.snr_db[0] - spiky.snr_db[0]
    # The burst enters only through the outermost weight (1.27 %).
    w_outer = plan.weights[0, 8]
    assert w_outer == pytest.approx(0.0127, abs=5e-4)
    assert noise_change == pytest.approx(
        w_outer * (dirty[1][0, 8] - clean[1][0, 8]) / base.rms_noise[0], rel=1e-9)
    assert noise_change < max_noise_change
    assert snr_change_db == pytest.approx(w_outer * seg_snr_drop, rel=1e-9)
    assert snr_change_db < 0.25
    # With equal weights the same burst moves the result about 9 times more.
    uniform = np.full_like(plan.weights, 1 / 9)
    flat = combine_segment_results(uniform, *dirty).rms_noise[0]
    flat_base = combine_segment_results(uniform, *clean).rms_noise[0]
    assert flat / flat_base - 1 > 7 * noise_change


def test_iter_segments_reads_lazily_from_disk(tmp_path, make_recording):
    rec = make_recording(fs_hz=FS_HZ, duration_s=3.0, extras=False)
    path = write_recording(tmp_path / "r.h5", rec)
    lazy = read_recording(path).ldv_velocity
    full = np.asarray(rec.ldv_velocity.data)
    # centres between samples (at a sample, an even window cannot be centred: Eq. 6 ties)
    plan = _plan(np.array([0.8, 1.5]) + 0.3 / FS_HZ, [SPEED_M_S] * 2, lazy.n_samples)
    for i in range(2):
        got = list(iter_sleeper_segments(lazy, plan, i))
        assert [k for k, _, _ in got] == list(range(9))
        for k, w, seg in got:
            # the samples with the spot on the sleeper at this offset (Eq. 6), found here
            mid = plan.centre_times_s[i] + plan.offsets_m[k] / SPEED_M_S
            a, b = _on_sleeper(0.0, FS_HZ, mid, WIDTH_M / SPEED_M_S / 2, full.size)
            np.testing.assert_array_equal(seg, full[a:b])
            assert w == plan.weights[i, k]


def test_combine_weighted_matches_brute_force_and_skips_nan():
    rng = generator(5, "combine")
    w = rng.uniform(0.1, 1, (20, 7))
    w /= w.sum(axis=1, keepdims=True)
    v = rng.normal(size=(20, 7))
    v[3, 2] = np.nan
    v[7, :] = np.nan
    out = combine_weighted(w, v)
    for i in range(20):
        ok = np.isfinite(v[i])
        expected = np.nan if not ok.any() else np.sum(w[i, ok] * v[i, ok]) / np.sum(w[i, ok])
        np.testing.assert_allclose(out[i], expected)
    assert np.isnan(out[7])
    metrics = combine_segment_results(w, np.abs(v), np.full_like(v, 0.5))
    assert metrics.n_segments[3] == 6 and metrics.n_segments[7] == 0
    np.testing.assert_allclose(snr_db_from_rms(np.array([1.0, 0.0]), np.array([0.1, 1.0])),
                               [20, np.nan])


def test_old_snr_db_warns_and_equals_snr_db_from_rms():
    import railldv.processing
    from railldv.processing.segmentation import snr_db

    vib, noise = np.array([1.0, 0.0, 2.0, np.nan]), np.array([0.1, 1.0, 0.0, 1.0])
    with pytest.warns(DeprecationWarning, match="snr_db_from_rms"):
        old = snr_db(vib, noise)
    np.testing.assert_array_equal(old, snr_db_from_rms(vib, noise))
    assert railldv.processing.snr_db is snr_db  # still exported for one release
