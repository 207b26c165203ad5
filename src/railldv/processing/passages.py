"""Sleeper passages and speed from the LDV channel itself (camera-free mode).

Concrete sleepers and ballast scatter the laser differently and only the
sleeper vibrates with the sleeper, so the LDV signal changes at every sleeper
edge and the change repeats at the pitch frequency v / d_s. Per frame of
``frame_s`` (1 ms) three features are taken (:func:`frame_features`):

- **jumps**: log of the mean sqrt|sample-to-sample change|; the demodulator's
  dropouts (random phase steps) are more frequent over the darker ballast;
- **vibration**: log of the squared change of the frame medians (a
  spike-robust low-pass): the sleeper's structural vibration while the spot is on it;
- **signal level** (``/ldv/signal_level``, where present): mean log level, higher
  over concrete.

Each is standardised (median, MAD) and the features are combined with the signs
of the physics (more level, more vibration, fewer jumps on the sleeper), then
re-weighted by their Fisher discriminant (mean difference over variance between
the frames the first pass puts on and off the sleepers). On the combined
sleeper indicator s:

1. the local pitch period P(t) is the best harmonic-sum frequency of s in windows
   of six slowest pitches (harmonics weighted by the Fourier coefficients of an
   on/off pattern of duty d / d_s, minus the interharmonics, which rejects half
   and double periods), median filtered over the windows;
2. the sleeper contrast o(t) is the mean of s over the sleeper width
   (d / d_s * P) minus its mean over the pitch around t;
3. the sleeper centres are the best chain of local maxima of o spaced by about P
   (dynamic programming, Ellis 2007), refined to sub-frame by a parabola through the peak;
   the period is then re-estimated from the chain's own intervals (median of 5)
   and the chain tracked again, three times, which follows accelerating and
   braking trains;
4. each sleeper's detection statistic z is its contrast over the noise of the
   contrast (from the frame-to-frame scatter of s); its confidence is
   Phi(z - 3) (0.5 at three noise sigmas, 0.98 at five).

Without a sleeper pattern (pure noise, a stationary train, slab track) a chain
of noise maxima still has a positive z (it is selected), but the frames midway
between its members are not selected and show no ballast: when the
median of the negated contrast there (``pattern_z``) is below
``min_pattern_z`` (4 noise sigmas), :func:`find_passages` raises
:class:`InputSignalError` instead of returning sleepers. Speeds follow from the
centres and d_s (a Savitzky-Golay derivative of the centre times over 9 sleepers,
:func:`smoothed_speeds_m_s`). The spacing d_s is an input: a wrong d_s scales the
speeds by the same factor and cannot be told from the signal.

Cost: one fused numba pass over the samples (branch-free median per frame), then
everything on the 1 kHz frames: two sets of windowed spectra (equal-weight and
Fisher-weighted indicator) and a beat tracker over the contrast's local maxima only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter
from scipy.signal import savgol_filter
from scipy.special import ndtr

from railldv.errors import InputSignalError, InvalidParameterError
from railldv.processing.passage_kernels import (
    best_pitch_frequencies,
    box_mean,
    frame_features,
    track_beats,
)
from railldv.processing.speed import sleeper_speeds_m_s
from railldv.recording import SAMPLE_CHUNK_ROWS, Channel
from railldv.units import KMH_PER_MS

#: Samples read at once: 16 storage chunks (4 MB of float32); each read opens the file.
READ_ROWS = 16 * SAMPLE_CHUNK_ROWS
#: Median ballast contrast [noise sigmas] below which the signal has no sleeper pattern.
MIN_PATTERN_Z = 4.0
#: Penalty weight of the beat tracker on log(interval / period)^2 (contrast units).
BEAT_ALPHA = 5.0
#: Re-estimates of the period from the beat chain's own intervals.
ROUNDS = 3
#: FFT length of the windowed spectra over the window's (rounded up to a power of 2): the
#: harmonic sums take the nearest bin, and twice the window already resolves the pitch
#: (8 found the same sleepers on the development seeds at twice the cost of the spectra).
PADDING = 2


@dataclass(frozen=True)
class PassageSearch:
    """Settings of the camera-free sleeper detection (speeds in km/h, SI otherwise)."""

    min_speed_kmh: float = 4.0
    max_speed_kmh: float = 160.0
    frame_s: float = 1e-3
    min_pattern_z: float = MIN_PATTERN_Z

    def check(self) -> None:
        if not 0 < self.min_speed_kmh < self.max_speed_kmh:
            raise InvalidParameterError(
                f"passage search speeds must satisfy 0 < min < max, got "
                f"{self.min_speed_kmh}:{self.max_speed_kmh} km/h")
        if not 0 < self.frame_s:
            raise InvalidParameterError("passage search frame_s must be > 0")


@dataclass(frozen=True, eq=False)
class SleeperPassages:
    """Sleeper centres found in the LDV signal (LDV clock) and what they rest on.

    Only sleepers the spot crosses wholly inside the record are kept.

    ``confidence`` is Phi(z - 3) per sleeper (z: the detection statistic);
    ``feature_weights`` are the weights of (jumps, vibration, signal level) in the
    sleeper indicator; ``pattern_z`` is the median ballast contrast between
    successive sleepers [noise sigmas], the evidence that there is a pattern at all.
    """

    centre_times_s: np.ndarray
    speeds_m_s: np.ndarray
    confidence: np.ndarray
    z: np.ndarray
    feature_weights: tuple[float, float, float]
    used_signal_level: bool
    pattern_z: float

    @property
    def n_sleepers(self) -> int:
        return len(self.centre_times_s)

    @property
    def median_z(self) -> float:
        return float(np.median(self.z))


def channel_features(velocity: Channel, level: Channel | None, frame_s: float
                     ) -> tuple[np.ndarray, float]:
    """(n_frames, 3) features of the whole channel, chunk by chunk; and the frame length [s]."""
    frame = max(8, round(frame_s * velocity.fs_hz))
    rows = max(frame, READ_ROWS // frame * frame)
    empty = np.zeros(0, np.float32)
    parts, previous = [], math.nan
    for start in range(0, velocity.n_samples - frame + 1, rows):
        stop = min(start + rows, velocity.n_samples)
        v = velocity.read(start, stop)
        lv = level.read(start, stop) if level is not None else empty
        parts.append(frame_features(v, lv, frame, previous))
        previous = float(v[-1])
    if not parts:
        raise InputSignalError(f"the LDV channel has fewer than {frame} samples")
    return np.concatenate(parts), frame / velocity.fs_hz


def _standardise(x: np.ndarray) -> np.ndarray:
    med = np.median(x)
    mad = 1.4826 * np.median(np.abs(x - med))
    return (x - med) / mad if mad > 0 else np.zeros_like(x)


def feature_matrix(features: np.ndarray, has_level: bool) -> np.ndarray:
    """Standardised (jumps, vibration, level) per frame, signed so that + means sleeper."""
    med = features[:, 1]
    step = np.diff(med, prepend=med[0])
    vib = np.log(step * step + 1e-18)
    vib = np.convolve(vib, np.ones(3) / 3, mode="same")  # a vibration period spans frames
    cols = [-_standardise(features[:, 0]), _standardise(vib),
            _standardise(features[:, 2]) if has_level else np.zeros(len(features))]
    return np.column_stack(cols)


def _windowed_periods(s: np.ndarray, window: int, p_lo: np.ndarray, p_hi: np.ndarray,
                      duty: float) -> tuple[np.ndarray, np.ndarray]:
    """Best harmonic-sum period in windows of ``window`` frames (hop window / 6).

    ``p_lo``, ``p_hi``: the period range searched, per frame (the window's centre);
    the score is :func:`~railldv.processing.passage_kernels.best_pitch_frequency`'s.
    Returns (window centres, periods) [frames].
    """
    hop = max(window // 6, 1)
    starts = np.arange(0, max(len(s) - window, 0) + 1, hop)
    n_fft = 1 << math.ceil(math.log2(PADDING * window))
    df = 1.0 / n_fft  # cycles per frame
    centres = starts + window // 2
    segments = s[starts[:, None] + np.arange(window)]
    segments = (segments - segments.mean(axis=1, keepdims=True)) * np.hanning(window)
    spectra = np.abs(np.fft.rfft(segments, n_fft, axis=1))
    c = np.minimum(centres, len(s) - 1)
    periods = 1.0 / best_pitch_frequencies(spectra, df, 1.0 / p_hi[c], 1.0 / p_lo[c], duty)
    return centres, median_filter(periods, size=min(5, periods.size | 1), mode="nearest")


def local_period_frames(s: np.ndarray, frame_s: float, spacing_m: float, width_m: float,
                        search: PassageSearch) -> np.ndarray:
    """Pitch period per frame [frames] from windowed harmonic sums of the indicator.

    First over windows of six slowest pitches and the whole speed range, then over
    windows of six of the periods found, within a factor 1.8 of them: short
    windows follow a changing speed, and the first pass keeps them off the half or
    double period.
    """
    n = len(s)
    p_max = spacing_m / (search.min_speed_kmh / KMH_PER_MS) / frame_s
    p_min = max(spacing_m / (search.max_speed_kmh / KMH_PER_MS) / frame_s, 4.0)
    window = int(min(n, math.ceil(6 * p_max)))
    if window < 2 * p_min:
        raise InputSignalError("the LDV record is too short to find sleepers in it")
    duty = width_m / spacing_m
    frames = np.arange(n)
    centres, periods = _windowed_periods(s, window, np.full(n, p_min), np.full(n, p_max), duty)
    first = np.interp(frames, centres, periods)
    short = int(min(n, max(math.ceil(6 * np.median(first)), math.ceil(4 * p_min))))
    if short >= window:
        return first
    lo, hi = np.maximum(first / 1.8, p_min), np.minimum(first * 1.8, p_max)
    centres, periods = _windowed_periods(s, short, lo, hi, duty)
    return np.interp(frames, centres, periods)


def sleeper_contrast(s: np.ndarray, period: np.ndarray, duty: float) -> np.ndarray:
    """Mean of s over the sleeper width minus its mean over the pitch, per frame."""
    cumsum = np.concatenate([[0.0], np.cumsum(s)])
    frames = np.arange(len(s))
    on = box_mean(cumsum, frames, np.maximum(np.rint(0.5 * duty * period), 1).astype(np.int64))
    pitch = box_mean(cumsum, frames, np.maximum(np.rint(0.5 * period), 1).astype(np.int64))
    return on - pitch


def _refine(o: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """Sub-frame peak positions by a parabola through each peak and its neighbours."""
    inner = np.clip(peaks, 1, len(o) - 2)
    a, b, c = o[inner - 1], o[inner], o[inner + 1]
    denom = a - 2 * b + c
    shift = np.where(denom < 0, 0.5 * (a - c) / np.where(denom < 0, denom, -1.0), 0.0)
    return inner + np.clip(shift, -0.5, 0.5)


def period_from_beats(peaks: np.ndarray, n_frames: int, period: np.ndarray) -> np.ndarray:
    """Local period [frames] from the intervals of a beat chain (median of 5), per frame.

    Follows speed changes faster than the windowed spectra can; intervals far from
    the windowed period (a missed or doubled beat) are ignored.
    """
    if peaks.size < 6:
        return period
    steps = np.diff(peaks).astype(float)
    mid = 0.5 * (peaks[1:] + peaks[:-1])
    ratio = steps / period[np.rint(mid).astype(np.int64)]
    keep = (ratio > 0.7) & (ratio < 1.4)
    if keep.sum() < 5:
        return period
    smooth = median_filter(steps[keep], size=5, mode="nearest")
    return np.interp(np.arange(n_frames), mid[keep], smooth)


def _chain(s: np.ndarray, period: np.ndarray, duty: float, rounds: int
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contrast, beat chain and period after ``rounds`` re-estimates from the chain."""
    for _ in range(rounds):
        o = sleeper_contrast(s, period, duty)
        period = period_from_beats(track_beats(o, period, BEAT_ALPHA), len(s), period)
    o = sleeper_contrast(s, period, duty)
    return o, track_beats(o, period, BEAT_ALPHA), period


def _detect(s: np.ndarray, period: np.ndarray, duty: float, rounds: int
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sub-frame centres, detection statistics, period and ballast contrasts of the chain."""
    o, peaks, period = _chain(s, period, duty, rounds)
    # The contrast's noise: s's frame-to-frame scatter through the two box means.
    noise = 1.4826 * np.median(np.abs(np.diff(s))) / math.sqrt(2)
    p = period[peaks]
    sigma = noise * np.sqrt(np.maximum(1 / np.maximum(duty * p, 1) - 1 / np.maximum(p, 1), 0))
    sigma = np.where(sigma > 0, sigma, np.inf)
    stat = o[peaks] / sigma
    # Between two sleepers lies ballast: a strongly negative contrast there is what a
    # chain of noise maxima lacks (its midpoints are not selected, so they sit near 0).
    # The ballast window spans 80 % of the gap between the sleepers.
    mid = np.rint(0.5 * (peaks[1:] + peaks[:-1])).astype(np.int64)
    if not mid.size:
        return _refine(o, peaks), stat, period, np.zeros(1)
    cumsum = np.concatenate([[0.0], np.cumsum(s)])
    p_mid = period[mid]
    gap = np.maximum(np.rint(0.4 * (1 - duty) * p_mid), 1).astype(np.int64)
    whole = np.maximum(np.rint(0.5 * p_mid), 1).astype(np.int64)
    contrast = box_mean(cumsum, mid, gap) - box_mean(cumsum, mid, whole)
    sigma_b = noise * np.sqrt(np.maximum(1 / (2 * gap + 1) - 1 / (2 * whole + 1), 0))
    ballast = -contrast / np.where(sigma_b > 0, sigma_b, np.inf)
    return _refine(o, peaks), stat, period, ballast


def smoothed_speeds_m_s(times_s: np.ndarray, sleeper_spacing_m: float,
                        window: int = 9) -> np.ndarray:
    """d_s / (dt / di): the derivative of a local cubic through ``window`` centres.

    The LDV-found centres scatter by about a millisecond; a Savitzky-Golay derivative
    over 9 sleepers averages that out and follows a changing acceleration (short
    runs fall back to :func:`sleeper_speeds_m_s`).
    """
    t = np.asarray(times_s, float)
    if t.size < window:
        return sleeper_speeds_m_s(t, sleeper_spacing_m)
    slope = savgol_filter(t, window, 3, deriv=1, mode="interp")
    if not np.all(slope > 0):
        return sleeper_speeds_m_s(t, sleeper_spacing_m)
    return sleeper_spacing_m / slope


def _fisher_weights(z: np.ndarray, centres: np.ndarray, period: np.ndarray,
                    duty: float, has_level: bool) -> np.ndarray:
    frames = np.arange(len(z))
    nearest = np.searchsorted(centres, frames).clip(1, len(centres) - 1)
    gap = np.minimum(np.abs(frames - centres[nearest - 1]), np.abs(frames - centres[nearest]))
    on = gap <= 0.5 * duty * period
    off = gap >= 0.5 * duty * period + 0.1 * period
    w = np.zeros(3)
    for j in range(3 if has_level else 2):
        a, b = z[on, j], z[off, j]
        var = 0.5 * (a.var() + b.var())
        w[j] = max((a.mean() - b.mean()) / var, 0.0) if var > 0 else 0.0
    return w if w.sum() > 0 else np.array([1.0, 1.0, float(has_level)])


def find_passages(velocity: Channel, sleeper_spacing_m: float, sleeper_width_m: float, *,
                  signal_level: Channel | None = None,
                  search: PassageSearch | None = None) -> SleeperPassages:
    """Sleeper centres, speeds and confidence from the LDV channel (module docstring).

    Raises
    ------
    InputSignalError
        The signal shows no sleeper pattern at d_s (median detection statistic
        below ``search.min_median_z``), or is too short.
    """
    search = search or PassageSearch()
    search.check()
    if not 0 < sleeper_width_m < sleeper_spacing_m:
        raise InvalidParameterError("need 0 < sleeper_width_m < sleeper_spacing_m")
    features, frame_s = channel_features(velocity, signal_level, search.frame_s)
    has_level = signal_level is not None
    duty = sleeper_width_m / sleeper_spacing_m
    z = feature_matrix(features, has_level)
    weights = np.array([1.0, 1.0, float(has_level)])
    s = _standardise(z @ weights)
    period = local_period_frames(s, frame_s, sleeper_spacing_m, sleeper_width_m, search)
    centres, stat, period, ballast = _detect(s, period, duty, ROUNDS)
    if len(centres) >= 4:
        weights = _fisher_weights(z, centres, period, duty, has_level)
        s = _standardise(z @ weights)
        period = local_period_frames(s, frame_s, sleeper_spacing_m, sleeper_width_m, search)
        centres, stat, period, ballast = _detect(s, period, duty, ROUNDS)
    pattern_z = float(np.median(ballast))
    if len(centres) < 3 or pattern_z < search.min_pattern_z:
        raise InputSignalError(
            f"no sleeper pattern in the LDV signal at a spacing of {sleeper_spacing_m:g} m "
            f"(median ballast contrast {pattern_z:.1f} noise sigmas < "
            f"{search.min_pattern_z:g} over {len(centres)} candidate sleepers); check /track "
            "sleeper_spacing_m and sleeper_width_m, or give the camera's sleeper times")
    # Only sleepers the spot crosses wholly inside the record: a cut one's centre is biased.
    half = 0.5 * sleeper_width_m / sleeper_spacing_m * period[np.rint(centres).astype(np.int64)]
    whole = (centres - half >= 0) & (centres + half <= len(z) - 1)
    centres, stat = centres[whole], stat[whole]
    times = velocity.t0_s + (centres + 0.5) * frame_s
    return SleeperPassages(
        centre_times_s=times, speeds_m_s=smoothed_speeds_m_s(times, sleeper_spacing_m),
        confidence=ndtr(stat - 3.0), z=stat,
        feature_weights=tuple(float(w) for w in weights / weights.sum()),
        used_signal_level=has_level, pattern_z=pattern_z)
