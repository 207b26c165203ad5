"""numba kernels of the camera-free sleeper detector (:mod:`railldv.processing.passages`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Level samples multiplied before one logarithm (>= 1e-6 each: the product stays >= 1e-120).
_LEVEL_RUN = 20


@njit(cache=True)
def _median3(a, b, c):
    return max(min(a, b), min(max(a, b), c))


#: Size of the part still searched below which :func:`median_in_place` sorts it.
_SMALL = 6


@njit(cache=True)
def median_in_place(buf, low, high):
    """Median of ``buf`` (as numpy's: the mean of the middle two for an even size).

    Quickselect with a three-way partition written without branches (each sample
    is stored to both scratch arrays ``low`` and ``high``, of ``buf``'s size, and
    the counts advance by the comparisons), so the unpredictable comparisons of
    noise cost no mispredicted jumps. The part kept becomes the array searched (the
    three arrays swap roles instead of copying it back), and the last few values
    are sorted by insertion. All three arrays are overwritten.
    """
    n = buf.size
    k = (n - 1) // 2
    pair = n % 2 == 0
    m = n
    above = np.inf  # the least value ranked above the part still searched
    while m > _SMALL:
        pivot = _median3(buf[0], buf[m // 2], buf[m - 1])
        n_low = 0
        n_high = 0
        for i in range(m):
            x = buf[i]
            low[n_low] = x
            n_low += x < pivot
            high[n_high] = x
            n_high += x > pivot
        n_equal = m - n_low - n_high
        if k < n_low:
            above = min(above, pivot)
            buf, low = low, buf
            m = n_low
        elif k < n_low + n_equal:
            if not pair or k + 1 < n_low + n_equal:
                return pivot
            for i in range(n_high):
                above = min(above, high[i])
            return 0.5 * (pivot + above)
        else:
            k -= n_low + n_equal
            buf, high = high, buf
            m = n_high
    for j in range(1, m):
        x = buf[j]
        i = j
        while i > 0 and buf[i - 1] > x:
            buf[i] = buf[i - 1]
            i -= 1
        buf[i] = x
    if not pair:
        return buf[k]
    return 0.5 * (buf[k] + (buf[k + 1] if k + 1 < m else above))


@njit(cache=True, fastmath={"reassoc", "contract"})
def frame_features(velocity, level, frame, previous):
    """Per frame of ``frame`` samples: log mean sqrt|jump|, median velocity, mean log level.

    One pass over the samples. The square root weighs the many moderate jumps of
    dropouts against the rare huge ones of speckle spikes (it separated sleeper and
    ballast frames 25 % better than the plain mean |jump| on the synthetic recordings).

    ``previous`` is the sample before ``velocity[0]`` (NaN: none); ``level`` is empty
    when the recording has no signal-level channel (column 2 is then 0). Samples
    past the last whole frame are ignored.
    """
    n_frames = velocity.size // frame
    out = np.zeros((n_frames, 3))
    buf = np.empty(frame)
    low = np.empty(frame)
    high = np.empty(frame)
    last = previous
    for k in range(n_frames):
        base = k * frame
        for i in range(frame):
            buf[i] = velocity[base + i]
        acc = 0.0
        for i in range(1, frame):
            acc += math.sqrt(abs(buf[i] - buf[i - 1]))
        count = frame - 1
        if not math.isnan(last):
            acc += math.sqrt(abs(buf[0] - last))
            count += 1
        last = buf[frame - 1]
        out[k, 0] = math.log(acc / max(count, 1) + 1e-9)
        out[k, 1] = median_in_place(buf, low, high)
        if level.size:
            out[k, 2] = _mean_log(level, base, frame)
    return out


@njit(cache=True)
def _mean_log(level, start, count):
    """Mean of log(max(level, 1e-6)) over ``count`` samples: one log per run of products."""
    total = 0.0
    product = 1.0
    for i in range(count):
        product *= max(float(level[start + i]), 1e-6)
        if (i + 1) % _LEVEL_RUN == 0:
            total += math.log(product)
            product = 1.0
    return (total + math.log(product)) / count


@njit(cache=True)
def best_pitch_frequency(spectrum, df, f_lo, f_hi, duty):
    """The f0 in ``f_lo, f_lo + df/2, ... < f_hi`` [cycles per frame] of the best harmonic sum.

    The sum is over the harmonics k f0 (k = 1, 2, 3) of the magnitude ``spectrum``
    (bins of ``df``), minus the interharmonics (k - 1/2) f0, each weighted by the
    Fourier coefficient |sin(pi k duty) / (pi k)| of an on/off pattern of duty
    ``duty``. The interharmonics are empty at the true pitch frequency but hold its
    fundamental at twice it, which rejects the half period.
    """
    step = df / 2
    count = max(math.ceil((f_hi - f_lo) / step), 1)
    weights = np.empty(3)
    for k in range(3):
        weights[k] = abs(math.sin(math.pi * (k + 1) * duty) / (math.pi * (k + 1)))
    best, arg = -np.inf, 0
    for i in range(count):
        f0 = f_lo + i * step
        score = 0.0
        for k in range(3):
            for shift, sign in ((0.0, 1.0), (-0.5, -1.0)):
                idx = int(np.rint((k + 1 + shift) * f0 / df))
                if idx < spectrum.size:
                    score += sign * weights[k] * spectrum[idx]
        if score > best:
            best, arg = score, i
    return f_lo + arg * step


@njit(cache=True)
def best_pitch_frequencies(spectra, df, f_lo, f_hi, duty):
    """:func:`best_pitch_frequency` of each row of ``spectra`` with its own ``f_lo[i]``,
    ``f_hi[i]`` (one call for all windows: a Python call per window cost more than it)."""
    out = np.empty(spectra.shape[0])
    for i in range(spectra.shape[0]):
        out[i] = best_pitch_frequency(spectra[i], df, f_lo[i], f_hi[i], duty)
    return out


@njit(cache=True)
def box_mean(cumsum, centre, half):
    """Mean of the series over ``centre - half ... centre + half`` from its cumulative sum.

    ``cumsum[i]`` is the sum of the first i values; the window is clipped to the series.
    """
    n = cumsum.size - 1
    out = np.empty(centre.size)
    for i in range(centre.size):
        lo = max(0, centre[i] - half[i])
        hi = min(n, centre[i] + half[i] + 1)
        out[i] = (cumsum[hi] - cumsum[lo]) / max(hi - lo, 1)
    return out


@njit(cache=True)
def local_maxima(strength):
    """Frames where ``strength`` exceeds its left neighbour and is not below its right one."""
    n = strength.size
    out = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        if (i == 0 or strength[i] > strength[i - 1]) and (
                i == n - 1 or strength[i] >= strength[i + 1]):
            out[m] = i
            m += 1
    return out[:m]


@njit(cache=True)
def track_beats(strength, period, alpha):
    """Dynamic-programming beat tracking (Ellis 2007) over the local maxima of ``strength``.

    ``score[i] = strength[i] + max_j (score[j] - alpha * log((i - j) / P_i)^2)`` over
    predecessors j at 0.6 ... 1.6 periods before i (P_i = ``period[i]`` frames). Beats
    are taken only at local maxima (:func:`local_maxima`): a chain member elsewhere has
    a neighbour that scores more at almost the same interval, and the candidates are a
    few per period instead of every frame. Returns the frames of the best chain, in order.
    """
    cand = local_maxima(strength)
    m = cand.size
    score = np.empty(m)
    back = np.full(m, -1, np.int64)
    for c in range(m):
        i = cand[c]
        p = period[i]
        log_p = math.log(p)
        longest, shortest = math.ceil(1.6 * p), math.floor(0.6 * p)
        best = 0.0
        arg = -1
        for j in range(c - 1, -1, -1):
            lag = i - cand[j]
            if lag > longest:
                break
            if lag < shortest:
                continue
            r = math.log(lag) - log_p
            value = score[j] - alpha * r * r
            if arg < 0 or value > best:
                best, arg = value, j
        if arg >= 0 and best > 0.0:
            score[c] = strength[i] + best
            back[c] = arg
        else:
            score[c] = strength[i]
    if m == 0:
        return np.zeros(0, np.int64)
    # End in the last period: the best-scoring candidate there (else the last one).
    tail = strength.size - math.ceil(period[strength.size - 1])
    end = m - 1
    for c in range(m - 1, -1, -1):
        if cand[c] < tail:
            break
        if score[c] > score[end]:
            end = c
    count = 0
    j = end
    while j >= 0:
        count += 1
        j = back[j]
    out = np.empty(count, np.int64)
    j = end
    for k in range(count - 1, -1, -1):
        out[k] = cand[j]
        j = back[j]
    return out
