"""Invariants every ``railldv.separate`` result must satisfy, whatever the input.

Used by the property tests (tests/separation/test_method.py) and the fuzz tests
(tests/test_fuzz.py). The references are computed here, not with railldv's code:
Step 1's indicator R_d from the Haar pairs, Step 3 with ``scipy.signal.butter`` and
``sosfiltfilt`` (odd padding of min(N - 1, ceil(3 fs / f_c)) samples, models.md).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage, signal


def _zero_phase(x, cutoff_hz, fs_hz, order, btype):
    sos = signal.butter(order, cutoff_hz, btype=btype, fs=fs_hz, output="sos")
    pad = max(0, min(x.shape[0] - 1, math.ceil(3.0 * fs_hz / cutoff_hz)))
    return signal.sosfiltfilt(sos, x, padtype="odd", padlen=pad)


def floor_subtracted(x1, fs_hz, f_low_hz, f_high_hz, alpha):
    """Reference of the robust method's optional in-band noise-floor subtraction, written
    apart from railldv.separation.spectral: the full complex FFT, the periodogram's 9-bin
    average by convolution with edge repetition, the noise level as the median over
    (f_H, 2 f_H) (not the Nyquist bin) / ln 2, gain max(0, 1 - alpha N / S) in
    [f_L, f_H)."""
    n = x1.shape[0]
    mean = np.mean(x1)
    spec = np.fft.fft(x1 - mean)
    freqs = np.abs(np.fft.fftfreq(n, 1.0 / fs_hz))
    half = np.fft.rfftfreq(n, 1.0 / fs_hz)
    power = np.abs(spec[: half.shape[0]]) ** 2
    band = (half > f_high_hz) & (half < min(2 * f_high_hz, fs_hz / 2))
    if band.sum() < 8 or not alpha > 0:
        return x1
    floor = np.median(power[band]) / math.log(2)
    if not floor > 0:
        return x1
    smooth = np.convolve(np.pad(power, 4, mode="edge"), np.ones(9) / 9, mode="valid")
    gain_half = np.where((half >= f_high_hz) | (half < f_low_hz), 1.0,
                         np.clip(1 - alpha * floor / np.maximum(smooth, 1e-300), 0, 1))
    gain = np.interp(freqs, half, gain_half)  # the negative frequencies mirror the positive
    return np.real(np.fft.ifft(gain * spec)) + mean


def pilot_lengths(fs_hz, f_high_hz):
    """The pilot's odd running-median lengths: 0.5, 0.7, 1, 1.5, 2, 3, 4 periods of f_H
    (the first a quarter period either side)."""
    period = fs_hz / f_high_hz
    first = 2 * max(1, round(period / 4.0)) + 1
    return [first] + [2 * max(1, round(period * m / 2.0)) + 1
                      for m in (0.7, 1.0, 1.5, 2.0, 3.0, 4.0)]


def _smoothed_power(z, m):
    """The 9-bin average of the periodogram of rfft bins 0..m-1 of ``z``, edges repeated,
    the mean's bin counted 0."""
    power = np.abs(z[:m]) ** 2
    power[0] = 0.0
    return np.convolve(np.pad(power, 4, mode="edge"), np.ones(9) / 9, mode="valid")


def spectral_line_bins(spectrum):
    """Which of the m bins of the rfft ``spectrum`` are spectral lines (bin 0 is never
    one): 9-bin average above 3 x (the periodogram's median over +-32 bins of bins
    1..m-1, nearest-value edges, by ``scipy.ndimage.median_filter``) / ln 2."""
    m = spectrum.shape[0]
    power = np.abs(spectrum) ** 2
    background = np.empty(m)
    background[1:] = ndimage.median_filter(power[1:], size=65, mode="nearest")
    background[0] = np.inf
    return _smoothed_power(spectrum, m) > 3.0 * (background / math.log(2))


def wiener_filtered(x1, filled, fs_hz, f_low_hz, f_high_hz, window, lines=True):
    """Reference of one pass of the robust method's optional empirical Wiener filter,
    written apart from railldv.separation.wiener: the pilot by
    ``scipy.ndimage.median_filter`` (nearest-value edges), the full complex FFT, both
    periodograms' 9-bin averages by convolution with edge repetition (the mean's bin
    counted 0), gain S_p / (S_p + S_r) in [f_L, f_H) (bin 0 never), 1 on x1's spectral
    lines (``lines``)."""
    pilot = ndimage.median_filter(filled, size=window, mode="nearest")
    n = x1.shape[0]
    spec, spec_p = np.fft.fft(x1), np.fft.fft(pilot)
    freqs = np.abs(np.fft.fftfreq(n, 1.0 / fs_hz))
    half = np.fft.rfftfreq(n, 1.0 / fs_hz)
    m = half.shape[0]

    s_p, s_r = _smoothed_power(spec_p, m), _smoothed_power(spec - spec_p, m)
    total = s_p + s_r
    inside = (half >= f_low_hz) & (half < f_high_hz) & (half > 0) & (total > 0)
    if lines:  # spectral lines keep G = 1: 9-bin average > 3 x (65-bin median / ln 2)
        inside &= ~spectral_line_bins(spec[:m])
    gain_half = np.where(inside, s_p / np.where(total > 0, total, 1.0), 1.0)
    gain = np.interp(freqs, half, gain_half)  # the negative frequencies mirror the positive
    return np.real(np.fft.ifft(gain * spec))


def adapted_length(s, lengths, loss=0.02):
    """robust._adapted_window from its docstring: the longest of ``lengths`` (shortest
    first) reached while each one's running median of ``s`` (every step-th sample,
    step = lengths[0] // 6, half-windows step times shorter, rounded) changes it by less
    than ``loss`` times its variance."""
    step = max(1, lengths[0] // 6)
    sd = s[::step]
    chosen = lengths[0]
    for k in lengths[1:]:
        half = max(1, (k // 2 + step // 2) // step)
        change = np.sum((ndimage.median_filter(sd, size=2 * half + 1, mode="nearest") - sd) ** 2)
        if not change < loss * np.sum((sd - sd.mean()) ** 2):
            break
        chosen = k
    return chosen


def wiener_passes(x1, filled, fs_hz, params, window):
    """(output, lengths used) of the Wiener filter's passes, written out with the
    references: pass 1 with the vote's ``window``, each further pass with the length
    adapted on Step 3's low-pass of the last output, stopping when it repeats."""
    used = [window]
    out = wiener_filtered(x1, filled, fs_hz, params.f_low_hz, params.f_high_hz, window)
    for _ in range(params.robust_wiener_passes - 1):
        low = _zero_phase(out, params.f_high_hz, fs_hz, params.filter_order, "lowpass")
        nxt = adapted_length(low, pilot_lengths(fs_hz, params.f_high_hz))
        if nxt == used[-1]:
            break
        used.append(nxt)
        out = wiener_filtered(x1, filled, fs_hz, params.f_low_hz, params.f_high_hz, nxt)
    return out, used


def shrunk_candidates(xs, x1, fs_hz, params):
    """What Step 3 may have band-passed for the robust method: x1, the floor-subtracted
    x1 and (with ``robust_wiener_passes``) its Wiener filter with each pilot length (the
    adapted length is not re-derived here; test_wiener checks the adaptation). ``xs`` is
    x0 on x1's scale (NaN at dropouts)."""
    if params.method != "robust":
        return [x1]
    shrunk = floor_subtracted(x1, fs_hz, params.f_low_hz, params.f_high_hz,
                              params.robust_floor_subtraction)
    out = [x1, shrunk]
    if params.robust_wiener_passes > 0:
        filled = np.where(np.isnan(xs), x1, xs)
        out += [wiener_filtered(shrunk, filled, fs_hz, params.f_low_hz, params.f_high_hz, w)
                for w in pilot_lengths(fs_hz, params.f_high_hz)]
    return out


def assert_separation_invariants(x, sep, fs_hz: float, params) -> None:
    """x0 = x1 + xi1, xi = xi1 + xi2, Step 3 = SciPy's zero-phase Butterworth on x1,
    NaN always labelled and unlabelled samples x0 exactly; for the paper's method also the
    label count and the largest R_d."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    for arr in (sep.raw, sep.imputed, sep.vibration, sep.large_spikes, sep.small_spikes,
                sep.noise, sep.labelled):
        assert arr.shape == (n,)
    finite = np.isfinite(x)
    missing = np.isnan(x)
    lab = np.asarray(sep.labelled, bool)
    # Step 1: NaN always labelled; (the paper's method) round-half-up of P % N labelled
    # (or every dropout); the robust method labels the samples its refinement rejected
    k = math.floor(params.spike_percent * n / 100.0 + 0.5)
    assert np.all(lab[missing])
    paper = params.method == "paper"
    assert not paper or int(lab.sum()) == max(k, int(missing.sum()))
    if paper and not missing.any() and 0 < k < n:
        # the labelled samples have the largest R_d = |x[2j] - x[2j+1]| / 2 (on the
        # paired samples; an odd last sample has R_d = 0)
        scale = float(np.max(np.abs(x)))
        xs = x / scale if scale > 0 else x
        r = np.zeros(n)
        m = n - n % 2
        r[:m] = np.repeat(np.abs(xs[0:m:2] - xs[1:m:2]) / 2, 2)
        if lab.any() and (~lab).any():
            assert r[lab].min() >= r[~lab].max() * (1 - 1e-12)
    # Step 2: unlabelled samples are x0 exactly, so xi1 is exactly 0 there
    np.testing.assert_array_equal(sep.raw[finite], x[finite])
    np.testing.assert_array_equal(sep.imputed[~lab], x[~lab])
    assert np.all(sep.large_spikes[~lab] == 0)
    assert np.isfinite(sep.imputed).all() and np.isfinite(sep.vibration).all()
    # xi1 = x0 - x1 and xi = xi1 + xi2, exactly as computed (NaN where x0 is NaN)
    np.testing.assert_array_equal(sep.large_spikes, sep.raw - sep.imputed)
    np.testing.assert_array_equal(sep.noise, sep.large_spikes + sep.small_spikes)
    assert np.all(np.isnan(sep.noise[missing]))
    assert np.isfinite(sep.noise[finite]).all()
    # Step 3 on x1: SciPy's zero-phase Butterworth at f_H (and f_L), to round-off
    # (relative to the input's scale, as the method works: subnormal details may vanish)
    scale = max(float(np.max(np.abs(sep.imputed))),
                float(np.max(np.abs(x[finite]), initial=0.0)))
    if scale == 0:
        assert np.all(sep.vibration == 0) and np.all(sep.small_spikes == 0)
        return
    x1 = sep.imputed / scale
    order = params.filter_order
    high = _zero_phase(x1, params.f_high_hz, fs_hz, order, "highpass")
    low_x1 = _zero_phase(x1, params.f_high_hz, fs_hz, order, "lowpass")
    # the robust method may subtract the in-band noise floor from x1 and Wiener-filter it
    # (where its refinement ran: otherwise x1 itself), and counts what it removed,
    # LP(x1) - LP(shrunk), in xi2
    errors = []
    for shrunk in shrunk_candidates(x / scale, x1, fs_hz, params):
        low = _zero_phase(shrunk, params.f_high_hz, fs_hz, order, "lowpass")
        small = high + low_x1 - low
        if params.f_low_hz > 0:
            low = _zero_phase(low, params.f_low_hz, fs_hz, order, "highpass")
        errors.append(max(np.max(np.abs(sep.vibration / scale - low)),
                          np.max(np.abs(sep.small_spikes / scale - small))))
    assert min(errors) < 1e-9, errors
