"""numba kernels of the camera-free sleeper detector (:mod:`railldv.processing.passages`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def frame_features(velocity, level, frame, previous):
    """Per frame of ``frame`` samples: log mean sqrt|jump|, median velocity, mean log level.

    The square root weighs the many moderate jumps of dropouts against the rare huge
    ones of speckle spikes (it separated sleeper and ballast frames 25 % better than
    the plain mean |jump| on the synthetic recordings).

    ``previous`` is the sample before ``velocity[0]`` (NaN: none); ``level`` is empty
    when the recording has no signal-level channel (column 2 is then 0). Samples
    past the last whole frame are ignored.
    """
    n_frames = velocity.size // frame
    out = np.zeros((n_frames, 3))
    buf = np.empty(frame)
    last = previous
    for k in range(n_frames):
        acc = 0.0
        count = 0
        for i in range(frame):
            x = float(velocity[k * frame + i])
            buf[i] = x
            if not math.isnan(last):
                acc += math.sqrt(abs(x - last))
                count += 1
            last = x
        out[k, 0] = math.log(acc / max(count, 1) + 1e-9)
        out[k, 1] = np.median(buf)
        if level.size:
            lv = 0.0
            for i in range(frame):
                lv += math.log(max(float(level[k * frame + i]), 1e-6))
            out[k, 2] = lv / frame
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
def track_beats(strength, period, alpha):
    """Dynamic-programming beat tracking (Ellis 2007) with a local period per frame.

    ``score[i] = strength[i] + max_j (score[j] - alpha * log((i - j) / P_i)^2)`` over
    predecessors j at 0.6 ... 1.6 periods before i (P_i = ``period[i]`` frames).
    Returns the frames of the best chain, in order.
    """
    n = strength.size
    score = np.empty(n)
    back = np.full(n, -1, np.int64)
    # log of every lag once: the inner loop then needs no logarithm.
    log_lag = np.log(np.maximum(np.arange(n + 1), 1).astype(np.float64))
    for i in range(n):
        p = period[i]
        log_p = math.log(p)
        lo = i - math.ceil(1.6 * p)
        hi = i - math.floor(0.6 * p)
        best = 0.0
        arg = -1
        for j in range(max(lo, 0), max(hi, 0) + 1):
            if j >= i:
                break
            r = log_lag[i - j] - log_p
            cand = score[j] - alpha * r * r
            if arg < 0 or cand > best:
                best, arg = cand, j
        if arg >= 0 and best > 0.0:
            score[i] = strength[i] + best
            back[i] = arg
        else:
            score[i] = strength[i]
    # End in the last period: the best-scoring frame there.
    tail = max(0, n - math.ceil(period[n - 1]))
    end = tail
    for i in range(tail, n):
        if score[i] > score[end]:
            end = i
    count = 0
    j = end
    while j >= 0:
        count += 1
        j = back[j]
    out = np.empty(count, np.int64)
    j = end
    for k in range(count - 1, -1, -1):
        out[k] = j
        j = back[j]
    return out
