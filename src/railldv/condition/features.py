"""Per-sleeper condition features of one run, normalised for speed.

Features (each a number per sleeper where lower or higher may both mean trouble):

``vibration_db``
    20 log10 of the RMS of the separated sleeper vibration [dB re 1 m/s];
``dominant_frequency``, ``centroid_frequency``
    natural logarithm of the dominant frequency and of the spectral centroid over
    [f_L, f_H] (differences are relative changes: 0.1 = 10 %);
``shape_<band>``
    level of each band minus the mean level of the bands [dB]: the spectrum's shape,
    independent of its level (needs the ``spectral_features`` of ``railldv process``);
``passage_db``
    the raw LDV velocity's level over the sleeper's pitch in [f_L, f_H] (Welch PSD,
    :mod:`railldv.processing.transfer`) [dB]: vibration plus noise, nothing separated
    (needs the ``passage_features`` of ``railldv process``);
``sleeper_db``
    the raw LDV level while the spot is on the sleeper only (the Eq. 6 window,
    :mod:`railldv.processing.sleeper_levels`), its bands weighted by what they say about
    the sleeper's vibration (:func:`snr_weighted_level_db`) [dB]: the samples where the
    sleeper's own vibration is seen, without the ballast between sleepers;
``quasi_static_m_s``
    the LDV's mean velocity while the spot is on the sleeper, the body's motion
    subtracted (:mod:`railldv.processing.quasi_static`) [m/s]: how fast the passing
    wheel's deflection bowl presses the sleeper down, below f_L, where most of its
    motion is (a missing pad: hardly at all; a void: more than its neighbours);
``transfer_db``
    where the recording had a force proxy, the sleeper's force-normalised transfer
    function (:mod:`railldv.processing.transfer`), 10 log10 of its mean |H1|^2 over the
    bands [dB re 1 (m/s)/N] (``passage_features`` again).

Speed: the vibration grows with speed and the spectrum shifts (Section 5.1). Each
feature's speed dependence is learnt from the run itself, a robust straight line in
log10(speed) (iteratively reweighted least squares, Tukey's biweight), and removed,
so every sleeper reads as at the run's median speed. A run at one speed (less than
5 % spread) is left as it is.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.stats import theilslopes

from railldv.condition.inputs import RunResults

MAD_TO_SIGMA = 1.4826
#: Tukey biweight tuning constant (95 % efficiency at the normal distribution).
BIWEIGHT_C = 4.685
#: log10 spread of the speeds below which no speed dependence is fitted (~5 %).
MIN_LOG_SPEED_SPREAD = 0.02

#: Feature name -> how a difference reads: "dB" (level difference) or "ratio" (log ratio).
FEATURE_UNITS = {"vibration_db": "dB", "dominant_frequency": "ratio",
                 "centroid_frequency": "ratio", "quasi_static_m_s": "m/s"}


@dataclass(frozen=True, eq=False)
class RunFeatures:
    """Speed-normalised features (n, F) of one run, with the columns they came from."""

    run: RunResults
    names: tuple[str, ...]
    values: np.ndarray
    speed_slopes: np.ndarray  # d feature / d log10(speed), 0 where not fitted


def _robust_line(x: np.ndarray, y: np.ndarray, iterations: int = 8) -> tuple[float, float]:
    """Intercept and slope of y on x: Theil-Sen start (on at most 400 points), then
    Tukey-biweight IRLS (efficient at the normal, blind to outliers)."""
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size < 5 or np.ptp(x) == 0:
        return (float(np.median(y)) if y.size else 0.0), 0.0
    step = max(1, x.size // 400)
    b, a = theilslopes(y[::step], x[::step])[:2]
    for _ in range(iterations):
        r = y - a - b * x
        scale = MAD_TO_SIGMA * np.median(np.abs(r))
        if not scale > 0:
            break
        u = r / (BIWEIGHT_C * scale)
        w = np.where(np.abs(u) < 1, (1 - u * u) ** 2, 0.0)
        sw = w.sum()
        if not sw > 0:
            break
        xm, ym = (w * x).sum() / sw, (w * y).sum() / sw
        sxx = (w * (x - xm) ** 2).sum()
        if not sxx > 0:
            break
        b = float((w * (x - xm) * (y - ym)).sum() / sxx)
        a = float(ym - b * xm)
    return float(a), float(b)


def raw_features(run: RunResults) -> tuple[tuple[str, ...], np.ndarray]:
    """The features before speed normalisation (see the module docstring)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        cols = {"vibration_db": 20.0 * np.log10(run.rms_vibration_m_s),
                "dominant_frequency": np.log(run.dominant_frequency_hz)}
        if np.isfinite(run.centroid_hz).any():
            cols["centroid_frequency"] = np.log(run.centroid_hz)
        if run.band_db.shape[1] >= 2:
            shape = run.band_db - np.nanmean(run.band_db, axis=1, keepdims=True)
            for k, name in enumerate(run.band_names):
                cols["shape_" + name.removeprefix("band_").removesuffix("_db")] = shape[:, k]
        for name, levels in (("passage_db", run.ldv_db), ("transfer_db", run.tf_db)):
            if levels is not None and levels.shape[1] and np.isfinite(levels).any():
                cols[name] = _mean_level_db(levels)
        on, off = run.on_db, run.off_db
        if (on is not None and off is not None and on.shape[1] and on.shape == off.shape
                and np.isfinite(on).any()):
            cols["sleeper_db"] = snr_weighted_level_db(on, off)
        if run.on_mean_m_s is not None and np.isfinite(run.on_mean_m_s).any():
            cols["quasi_static_m_s"] = run.on_mean_m_s
    names = tuple(cols)
    values = np.column_stack([np.where(np.isfinite(v), v, np.nan) for v in cols.values()])
    return names, values


def _mean_level_db(levels_db: np.ndarray) -> np.ndarray:
    """Per row, 10 log10 of the mean power of the finite band levels (NaN: none)."""
    power = 10.0 ** (levels_db / 10.0)
    n_finite = np.isfinite(power).sum(axis=1)
    mean = np.nansum(power, axis=1) / np.maximum(n_finite, 1)
    return np.where(n_finite > 0, 10.0 * np.log10(mean), np.nan)


def snr_weighted_level_db(on_db: np.ndarray, off_db: np.ndarray) -> np.ndarray:
    """Per row, 10 log10 of sum_b w_b P_b over the bands of the on-sleeper levels P_b,
    with the weights of the likelihood-ratio detector of a Gaussian signal of PSD S_b in
    noise of PSD N_b, w_b = S_b / (N_b (S_b + N_b)) (normalised to sum 1).

    Why weights: in the bands where the sleepers barely rise above the noise (at
    20 km/h, 216-300 Hz: 13 dB below it on the development line) a plain power sum is
    mostly noise, and its scatter hides a sleeper that stopped moving. Both spectra are
    learnt from the run: N_b, the median over the sleepers of the ballast level (where
    the spot sees 0.3 of the sleepers' motion: mostly noise), and S_b, the median
    on-sleeper level less N_b (0 when not above it). Falls back to the plain mean when
    no band rises above its noise.
    """
    power, noise = 10.0 ** (on_db / 10.0), 10.0 ** (off_db / 10.0)
    with warnings.catch_warnings():  # all-NaN bands give NaN, weighted 0 below
        warnings.simplefilter("ignore", RuntimeWarning)
        n_b = np.nanmedian(noise, axis=0)
        s_b = np.maximum(np.nanmedian(power, axis=0) - n_b, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.nan_to_num(s_b / (n_b * (s_b + n_b)))
    if not w.sum() > 0:
        return _mean_level_db(on_db)
    w = w / w.sum()
    finite = np.isfinite(power)
    weight = np.where(finite, w[None, :], 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        level = np.where(finite, power, 0.0) @ w / weight
        return np.where(weight > 0, 10.0 * np.log10(level), np.nan)


def run_features(run: RunResults) -> RunFeatures:
    """Features of ``run`` with their speed dependence removed (at the median speed)."""
    names, values = raw_features(run)
    log_v = np.log10(run.speed_kmh)
    ok = np.isfinite(log_v)
    slopes = np.zeros(len(names))
    if ok.sum() >= 5:
        spread = np.subtract(*np.nanpercentile(log_v, [95, 5]))
        if spread >= MIN_LOG_SPEED_SPREAD:
            ref = float(np.nanmedian(log_v))
            for f in range(len(names)):
                _, slopes[f] = _robust_line(log_v, values[:, f])
                values[:, f] = values[:, f] - slopes[f] * (log_v - ref)
    return RunFeatures(run, names, values, slopes)


def feature_unit(name: str) -> str:
    """"dB", "ratio" or "m/s": how a difference of feature ``name`` reads."""
    return FEATURE_UNITS.get(name, "dB")
