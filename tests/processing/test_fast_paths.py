"""The pipeline's fast paths give the bits of the straightforward code they replace.

Each fast path exists for speed only (``railldv bench recordings``); the results of
``railldv process`` must not move by one bit, so each is compared here with the plain
numpy/scipy expression it stands for, on inputs that reach the edge cases.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.signal.windows import hann

from railldv.metrics import nan_rms
from railldv.processing import integrate
from railldv.processing.integrate import (
    RecentWindows,
    WindowedIntegrator,
    column_mean,
    highpass_magnitude,
    integrate_acceleration,
)
from railldv.processing.quality import vibration_mean_square_se
from railldv.processing.segment_metrics import segment_metrics
from railldv.processing.spectrum import periodic_hann

FS = 100e3

_finite = st.floats(-1e12, 1e12, allow_nan=False, allow_infinity=False, width=64)


def _bits(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x).view(np.uint64)


@settings(max_examples=60, deadline=None)
@given(hnp.arrays(np.float64, st.tuples(st.integers(1, 300), st.integers(1, 10)),
                  elements=_finite))
def test_column_mean_is_numpys_row_mean_to_the_bit(a):
    np.testing.assert_array_equal(_bits(column_mean(a)), _bits(a.mean(axis=1)))


def test_column_mean_of_negative_zeros_is_numpys_positive_zero():
    # found by hypothesis: numpy's sum starts from +0.0, so a row of -0.0 means +0.0
    a = np.full((3, 4), -0.0)
    a[0, 1] = -1e-300
    for k in range(1, 5):
        np.testing.assert_array_equal(_bits(column_mean(a[:, :k])), _bits(a[:, :k].mean(axis=1)))


def test_column_mean_on_large_magnitudes_and_many_columns():
    # Spread magnitudes make the order of the additions visible in the last bits.
    rng = np.random.default_rng(3)
    for k in range(1, 12):
        a = rng.standard_normal((20_001, k)) * 10.0 ** rng.integers(-8, 8, (20_001, k))
        np.testing.assert_array_equal(_bits(column_mean(a)), _bits(a.mean(axis=1)))


@settings(max_examples=80, deadline=None)
@given(st.integers(2, 40_000))
def test_periodic_hann_is_scipys_to_the_bit(n):
    np.testing.assert_array_equal(_bits(periodic_hann(n)), _bits(hann(n, sym=False)))


def _integrate_uncached(acc: np.ndarray, fs_hz: float, highpass_hz: float,
                        pad_factor: float = 2.0) -> np.ndarray:
    """The integration as written before the gain and ramp were kept for reuse."""
    a = np.asarray(acc, float)
    n = a.shape[0]
    t = np.arange(n, dtype=float)
    t -= t.mean()
    slope = (t * a).sum(axis=0) / float(t @ t)
    a = a - a.mean(axis=0) - slope * t
    from scipy import fft as sp_fft

    n_fft = sp_fft.next_fast_len(max(n, int(np.ceil(pad_factor * n))), real=True)
    spectrum = sp_fft.rfft(a, n_fft)
    freq = sp_fft.rfftfreq(n_fft, 1.0 / fs_hz)
    gain = np.zeros(freq.shape, complex)
    gain[1:] = highpass_magnitude(freq[1:], highpass_hz, 4) / (2j * np.pi * freq[1:])
    return sp_fft.irfft(spectrum * gain, n_fft)[:n]


def test_cached_integration_gain_gives_the_bits_of_a_fresh_design():
    rng = np.random.default_rng(5)
    integrate._cached_gain.cache_clear()
    integrate._cached_ramp.cache_clear()
    for n, fc in ((50_000, 20.0), (50_000, 20.0), (50_000, 7.5), (31_337, 20.0)):
        acc = rng.standard_normal(n) + 0.3
        np.testing.assert_array_equal(_bits(integrate_acceleration(acc, FS, fc)),
                                      _bits(_integrate_uncached(acc, FS, fc)))
    # the cache is shared: whoever holds a cached gain must not be able to change it
    assert not integrate._cached_gain(1024, FS, 20.0, 4).flags.writeable


def test_windowed_integrator_averages_columns_as_numpy_does():
    rng = np.random.default_rng(6)
    n = 70_000
    acc = rng.standard_normal((n, 3)) * np.array([1.0, 1e-6, 1e6])
    integrator = WindowedIntegrator(lambda a, b: acc[a:b], n, FS, 20.0, window=1 << 15)
    margin = integrator.margin
    hi = min(n, (1 << 15) + margin)
    direct = _integrate_uncached(acc[:hi].mean(axis=1), FS, 20.0, pad_factor=1.0)
    np.testing.assert_array_equal(_bits(integrator.velocity(0, 1 << 15)),
                                  _bits(direct[: 1 << 15]))


_with_gaps = st.one_of(_finite, st.just(float("nan")), st.floats(-1e200, 1e200, width=64))


@settings(max_examples=80, deadline=None)
@given(hnp.arrays(np.float64, st.integers(0, 400), elements=_with_gaps),
       hnp.arrays(np.float64, st.integers(0, 400), elements=_with_gaps))
def test_segment_metrics_are_the_plain_metrics_to_the_bit(vibration, noise):
    with np.errstate(over="ignore", invalid="ignore"):  # squares of 1e200 overflow in both
        fast = segment_metrics(vibration, noise)
        plain = (nan_rms(vibration), nan_rms(noise), vibration_mean_square_se(vibration))
    np.testing.assert_array_equal(_bits(np.array(fast)), _bits(np.array(plain)))


def test_segment_metrics_on_a_separation_with_dropouts():
    rng = np.random.default_rng(8)
    vibration = 1e-4 * rng.standard_normal(9_001)
    noise = 1e-3 * rng.standard_normal(9_001)
    noise[rng.random(9_001) < 0.02] = np.nan  # dropouts
    fast = segment_metrics(vibration, noise)
    plain = (nan_rms(vibration), nan_rms(noise), vibration_mean_square_se(vibration))
    np.testing.assert_array_equal(_bits(np.array(fast)), _bits(np.array(plain)))
    # float32 input keeps the plain path (nan_rms keeps float32 precision)
    assert segment_metrics(vibration.astype(np.float32), noise)[0] == nan_rms(
        vibration.astype(np.float32))


def test_shared_windows_are_reused_only_for_the_same_channel():
    rng = np.random.default_rng(9)
    n = 100_000
    acc = rng.standard_normal(n)
    reads = []

    def read(a, b):
        reads.append((a, b))
        return acc[a:b]

    shared = RecentWindows(8)
    first = WindowedIntegrator(read, n, FS, 20.0, window=1 << 15, shared=shared, channel="a")
    v1 = first.velocity(30_000, 40_000)  # windows 0 and 1
    n_reads = len(reads)
    second = WindowedIntegrator(read, n, FS, 20.0, window=1 << 15, shared=shared, channel="a")
    np.testing.assert_array_equal(second.velocity(30_000, 40_000), v1)
    assert len(reads) == n_reads  # both windows came from the first integrator
    other = WindowedIntegrator(read, n, FS, 7.5, window=1 << 15, shared=shared, channel="a")
    other.velocity(30_000, 40_000)  # another cut-off: integrated anew
    assert len(reads) == n_reads + 2
    alone = WindowedIntegrator(lambda a, b: acc[a:b], n, FS, 20.0, window=1 << 15)
    np.testing.assert_array_equal(_bits(alone.velocity(30_000, 40_000)), _bits(v1))


def test_a_rewritten_file_is_not_read_from_the_shared_windows(tmp_path, make_recording):
    from railldv.io import write_recording
    from railldv.processing.pipeline import process_recording
    from railldv.recording import Channel

    def with_body(seed: int):
        rec = make_recording()
        rng = np.random.default_rng(seed)
        rec.body_acceleration = Channel(rng.standard_normal((rec.ldv_velocity.n_samples, 2)),
                                        rec.ldv_velocity.fs_hz, "m/s^2")
        return rec

    opts = {"block_sleepers": 4, "passage_check": False}
    path = tmp_path / "run.h5"
    write_recording(path, with_body(1))
    first = process_recording(path, options=opts).sleepers
    write_recording(path, with_body(2))  # same path, same shapes, another body motion
    again = process_recording(path, options=opts).sleepers
    fresh = process_recording(write_recording(tmp_path / "fresh.h5", with_body(2)),
                              options=opts).sleepers
    np.testing.assert_array_equal(again["rms_vibration_m_s"], fresh["rms_vibration_m_s"])
    assert not np.array_equal(first["rms_vibration_m_s"], fresh["rms_vibration_m_s"],
                              equal_nan=True)


def test_batched_pitch_search_is_the_per_window_search():
    from railldv.processing.passage_kernels import best_pitch_frequencies, best_pitch_frequency

    rng = np.random.default_rng(10)
    spectra = np.abs(rng.standard_normal((40, 2049)))
    f_lo = rng.uniform(1 / 600, 1 / 100, 40)
    f_hi = f_lo * rng.uniform(1.5, 8.0, 40)
    df = 1.0 / 4096
    expected = [best_pitch_frequency(spectra[i], df, f_lo[i], f_hi[i], 0.4) for i in range(40)]
    np.testing.assert_array_equal(best_pitch_frequencies(spectra, df, f_lo, f_hi, 0.4),
                                  expected)
