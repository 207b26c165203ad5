"""Robust anomaly scores per sleeper position: neighbourhood, population, runs combined.

For each run and feature (:mod:`railldv.condition.features`), a sleeper's *neighbourhood
residual* is its value minus the median of its neighbours on the line (``neighbours`` on
each side, the ``skip_adjacent`` nearest left out: a void pushes its load onto them), and
its *population residual* its value minus the run's median. Medians make both robust to
the defects themselves.

Uncertainty. How much a residual scatters on sound track depends on how well the sleeper
was measured. It is learnt from the run: the residuals are binned by SNR and each bin's
robust scale (1.4826 x MAD) is taken as the residual's standard deviation at that SNR
(made non-increasing with SNR, interpolated between bins). A sleeper measured at low SNR
thus gets a wide uncertainty instead of a false alarm.

Runs. Recordings of one line are matched by chainage (sleepers within
``position_tolerance_spacings`` of one position are one sleeper). At each position the
runs' residuals are averaged with weights 1 / sigma_run^2; the average's own scale is
again estimated robustly, in bins of its nominal uncertainty (Sum 1 / sigma^2)^-1/2,
which separates positions seen once from those seen twice and keeps the support scatter
(the same in every run) from counting as noise that averages away. z = residual / scale.

Score and flag. Under the null of a sound sleeper each z is standard normal; with
Sidak's correction over the F features the p-value of the largest |z| is
1 - (1 - 2 Phi(-max|z|))^F (conservative when features correlate). The anomaly score is
that p-value written in sigma, Phi^-1(1 - p / 2), the |z| of one normal variable as
unlikely: higher = more anomalous, comparable between sleepers with different numbers of
features. A sleeper is flagged when p < ``false_flag_rate``: on sound track whose
features are normal about that share of sleepers is flagged (heavier tails flag more; see
the campaign study for the rate measured on simulated lines).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri
from scipy.stats import chi2

from railldv.condition.features import RunFeatures
from railldv.condition.settings import ConditionSettings

MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True, eq=False)
class Scores:
    """Per position (sorted): residuals, z, score, p-value, flags; runs as columns."""

    position: np.ndarray  # integer position: round(chainage / spacing)
    feature_names: tuple[str, ...]
    residual: np.ndarray  # (P, F) combined neighbourhood residual (feature units)
    z: np.ndarray  # (P, F)
    z_population: np.ndarray  # (P, F)
    scale: np.ndarray  # (P, F) 1-sigma of the combined residual
    run_z: np.ndarray  # (R, P, F), NaN where a run has no value
    n_recordings: np.ndarray  # (P,)
    snr_db: np.ndarray  # (P,) mean over the runs
    score: np.ndarray  # (P,)
    p_value: np.ndarray  # (P,)
    flagged: np.ndarray  # (P,)
    deciding: np.ndarray  # (P,) index of the feature with the largest |z| (-1: none)
    seen: np.ndarray  # (P,) runs whose own z of the deciding feature agrees


def _grid(runs: list[RunFeatures], spacing_m: float):
    """Positions of every run's sleepers (whole spacings from the first run's first
    sleeper) and the union of positions."""
    origin = float(runs[0].run.chainage_m.min()) if runs and runs[0].run.n else 0.0
    pos = [np.rint((r.run.chainage_m - origin) / spacing_m).astype(np.int64) for r in runs]
    union = np.unique(np.concatenate(pos)) if pos else np.empty(0, np.int64)
    return pos, union


def mean_chainage(runs: list[RunFeatures], spacing_m: float) -> np.ndarray:
    """Each position's chainage: the mean of the runs' measured chainages there [m]."""
    pos, union = _grid(runs, spacing_m)
    total = np.zeros(union.size)
    count = np.zeros(union.size)
    for run, p in zip(runs, pos, strict=True):
        idx = np.searchsorted(union, p)
        np.add.at(total, idx, run.run.chainage_m)
        np.add.at(count, idx, 1.0)
    return total / np.maximum(count, 1.0)


def neighbour_median(values: np.ndarray, positions: np.ndarray, settings: ConditionSettings,
                     min_count: int = 3) -> np.ndarray:
    """Median of each sleeper's neighbours by position (NaN where fewer than ``min_count``)."""
    lo, hi = int(positions.min()), int(positions.max())
    k = settings.neighbours
    grid = np.full((hi - lo + 1 + 2 * k, values.shape[1]), np.nan)
    grid[positions - lo + k] = values
    offsets = [o for o in range(-k, k + 1) if abs(o) > settings.skip_adjacent]
    rows = positions - lo + k
    stack = np.stack([grid[rows + o] for o in offsets], axis=1)  # (n, 2K', F)
    count = np.isfinite(stack).sum(axis=1)
    with warnings.catch_warnings():  # all-NaN windows give NaN, as wanted
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(stack, axis=1)
    return np.where(count >= min_count, med, np.nan)


def robust_scale(x: np.ndarray) -> float:
    """1.4826 x MAD of the finite values (NaN if fewer than 3)."""
    x = x[np.isfinite(x)]
    if x.size < 3:
        return float("nan")
    s = MAD_TO_SIGMA * float(np.median(np.abs(x - np.median(x))))
    return s if s > 0 else float(np.std(x)) or float("nan")


def pool_adjacent_violators(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The non-decreasing sequence closest to ``values`` in weighted least squares."""
    blocks: list[list[float]] = []  # [mean, weight, count]
    for v, w in zip(values, weights, strict=True):
        blocks.append([float(v), float(w), 1])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            v2, w2, c2 = blocks.pop()
            v1, w1, c1 = blocks.pop()
            blocks.append([(v1 * w1 + v2 * w2) / (w1 + w2), w1 + w2, c1 + c2])
    return np.concatenate([np.full(c, v) for v, _, c in blocks])


def binned_scale(residual: np.ndarray, by: np.ndarray, settings: ConditionSettings,
                 increasing: bool) -> np.ndarray:
    """Per-sample scale of ``residual`` as a function of ``by`` (bins of equal counts).

    Bins hold at least ``min_per_bin`` samples and never split equal values of ``by``;
    each bin's robust variance, made monotone in ``by`` by pool-adjacent-violators
    (``increasing``: the scale only grows with ``by``, True for an uncertainty, False for
    an SNR), is interpolated linearly between the bins' medians of ``by``.
    """
    ok = np.isfinite(residual) & np.isfinite(by)
    out = np.full(residual.shape, np.nan)
    n = int(ok.sum())
    if n < 3:
        return out
    b, r = by[ok], residual[ok]
    order = np.argsort(b, kind="stable")
    b, r = b[order], r[order]
    n_bins = max(1, min(settings.calibration_bins, n // settings.min_per_bin))
    cuts = np.unique(np.searchsorted(b, b[(np.arange(1, n_bins) * n) // n_bins], "left"))
    cuts = cuts[(cuts > 0) & (cuts < n)]
    chunks = np.split(np.arange(n), cuts)
    chunks = [c for c in chunks if c.size]
    centres = np.array([np.median(b[c]) for c in chunks])
    var = np.array([robust_scale(r[c]) ** 2 for c in chunks])
    var = np.where(np.isfinite(var), var, np.nanmax(var) if np.isfinite(var).any() else 1.0)
    counts = np.array([c.size for c in chunks], float)
    if increasing:
        var = pool_adjacent_violators(var, counts)
    else:
        var = pool_adjacent_violators(var[::-1], counts[::-1])[::-1]
    scales = np.sqrt(var)
    have = np.isfinite(by)
    out[have] = scales[0] if len(chunks) == 1 else np.interp(by[have], centres, scales)
    return out


def _combine(res: list[np.ndarray], sig: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Inverse-variance mean over runs (R, P) and its nominal uncertainty."""
    r = np.stack(res)
    s = np.stack(sig)
    w = np.where(np.isfinite(r) & np.isfinite(s) & (s > 0), 1.0 / np.where(s > 0, s, 1) ** 2,
                 0.0)
    total = w.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(total > 0, (w * np.nan_to_num(r)).sum(axis=0) / total, np.nan)
        nominal = np.where(total > 0, 1.0 / np.sqrt(total), np.nan)
    return mean, nominal


def score_runs(runs: list[RunFeatures], settings: ConditionSettings,
               spacing_m: float) -> Scores:
    """Scores of every position seen by ``runs`` (one line; see the module docstring)."""
    names = tuple(dict.fromkeys(n for r in runs for n in r.names))
    pos, union = _grid(runs, spacing_m)
    n_p, n_f = union.size, len(names)
    per_run: dict[str, list[np.ndarray]] = {"nbr": [], "pop": [], "sig_n": [], "sig_p": [],
                                            "z": [], "snr": []}
    for run, p in zip(runs, pos, strict=True):
        x = np.full((run.run.n, n_f), np.nan)
        for f, name in enumerate(names):
            if name in run.names:
                x[:, f] = run.values[:, run.names.index(name)]
        nbr = x - neighbour_median(x, p, settings)
        popr = x - np.nanmedian(x, axis=0, keepdims=True) if x.size else x
        snr = run.run.snr_db
        sig_n = np.column_stack([binned_scale(nbr[:, f], snr, settings, increasing=False)
                                 for f in range(n_f)])
        sig_p = np.column_stack([binned_scale(popr[:, f], snr, settings, increasing=False)
                                 for f in range(n_f)])
        idx = np.searchsorted(union, p)
        for key, value in (("nbr", nbr), ("pop", popr), ("sig_n", sig_n), ("sig_p", sig_p)):
            full = np.full((n_p, n_f), np.nan)
            full[idx] = value
            per_run[key].append(full)
        zr = np.full((n_p, n_f), np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            zr[idx] = nbr / sig_n
        per_run["z"].append(zr)
        snr_full = np.full(n_p, np.nan)
        snr_full[idx] = snr
        per_run["snr"].append(snr_full)
    residual, nominal = _combine(per_run["nbr"], per_run["sig_n"])
    pop, pop_nominal = _combine(per_run["pop"], per_run["sig_p"])
    scale = np.column_stack([binned_scale(residual[:, f], nominal[:, f], settings, True)
                             for f in range(n_f)])
    pop_scale = np.column_stack([binned_scale(pop[:, f], pop_nominal[:, f], settings, True)
                                 for f in range(n_f)])
    with np.errstate(invalid="ignore", divide="ignore"):
        z = residual / scale
        z_pop = pop / pop_scale
    run_z = np.stack(per_run["z"]) if runs else np.empty((0, n_p, n_f))
    return finish_scores(union, names, residual, z, z_pop, scale, run_z,
                         np.stack(per_run["snr"]) if runs else np.empty((0, n_p)), settings)


#: |z| beyond this is clipped before the features' correlation is estimated.
WINSOR_Z = 3.0


def robust_correlation(z: np.ndarray) -> np.ndarray:
    """Correlation of the columns of ``z`` (rows with every value), each clipped at
    +/- WINSOR_Z so that the anomalies do not make it; identity if too few rows."""
    full = np.isfinite(z).all(axis=1)
    n_f = z.shape[1]
    if full.sum() < max(10, 3 * n_f):
        return np.eye(n_f)
    clipped = np.clip(z[full], -WINSOR_Z, WINSOR_Z)
    corr = np.corrcoef(clipped, rowvar=False)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    np.fill_diagonal(corr, 1.0)
    return corr + 1e-3 * np.eye(n_f)  # keeps it invertible when two features coincide


def mahalanobis_p(z: np.ndarray, corr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Chi-square p-value of d^2 = z' R^-1 z per row (over its finite features) and d^2."""
    finite = np.isfinite(z)
    d2 = np.full(z.shape[0], np.nan)
    dof = finite.sum(axis=1)
    patterns, inverse = np.unique(finite, axis=0, return_inverse=True)
    for k, pattern in enumerate(patterns):
        rows = np.flatnonzero(inverse.ravel() == k)
        if not pattern.any():
            continue
        sub = np.linalg.inv(corr[np.ix_(pattern, pattern)])
        zk = z[np.ix_(rows, pattern)]
        d2[rows] = np.einsum("ij,jk,ik->i", zk, sub, zk)
    p = np.where(dof > 0, chi2.sf(np.nan_to_num(d2), np.maximum(dof, 1)), np.nan)
    return p, d2


#: Degrees of freedom of the Student-t null are kept within these bounds.
T_DOF_RANGE = (2.5, 200.0)


def feature_tails(z: np.ndarray, settings: ConditionSettings) -> np.ndarray:
    """Two-sided tail probability of each |z| under the null of a sound sleeper.

    ``normal``: 2 Phi(-|z|). ``student``: Student t with ``null_dof`` degrees of freedom
    (z is already scaled). ``student-fit``: a Student t (location 0) fitted by maximum
    likelihood to each feature's z over the line (at least 30 values; what the defects
    pull makes the null heavier, so the fit errs on the side of fewer flags).
    """
    from scipy.stats import t as student

    out = np.full(z.shape, np.nan)
    for f in range(z.shape[1]):
        col = z[:, f]
        ok = np.isfinite(col)
        if settings.null == "normal":
            out[ok, f] = 2.0 * ndtr(-np.abs(col[ok]))
            continue
        dof, scale = settings.null_dof, 1.0
        if settings.null == "student-fit" and ok.sum() >= 30:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                dof, _, scale = student.fit(col[ok], floc=0.0)
        dof = float(np.clip(dof, *T_DOF_RANGE))
        out[ok, f] = 2.0 * student.sf(np.abs(col[ok]) / scale, dof)
    return out


def finish_scores(position, names, residual, z, z_pop, scale, run_z, run_snr,
                  settings: ConditionSettings) -> Scores:
    """Score, p-value, flag, deciding feature and agreement of the runs.

    The score is in sigma: the |z| of a single normal feature with the same two-sided
    p-value, so ``max`` and ``mahalanobis`` read alike.
    """
    scored = np.array(settings.scored_mask(tuple(names)), bool)
    zs = np.where(scored[None, :], z, np.nan)
    absz = np.abs(zs)
    finite = np.isfinite(absz)
    n_feat = finite.sum(axis=1)
    if settings.combine == "mahalanobis":
        p_value, _ = mahalanobis_p(zs, robust_correlation(zs))
    else:
        tails = feature_tails(zs, settings)
        least = np.where(n_feat > 0, np.nanmin(np.where(finite, tails, np.inf), axis=1), 1.0)
        p_value = -np.expm1(n_feat * np.log1p(-np.minimum(least, 1 - 1e-16)))
    p_value = np.where(n_feat > 0, p_value, np.nan)
    score = np.where(n_feat > 0, -ndtri(np.clip(np.nan_to_num(p_value, nan=1.0), 1e-300, 1.0)
                                        / 2.0), np.nan)
    flagged = np.nan_to_num(p_value, nan=1.0) < settings.false_flag_rate
    deciding = np.where(n_feat > 0, np.argmax(np.where(finite, absz, -1.0), axis=1), -1)
    rows = np.arange(position.size)
    pick = np.clip(deciding, 0, None)
    sign = np.sign(z[rows, pick])
    runs_z = run_z[:, rows, pick] if run_z.size else np.empty((0, rows.size))
    seen = ((np.abs(runs_z) > settings.seen_z) & (np.sign(runs_z) == sign)).sum(axis=0)
    n_rec = np.isfinite(run_snr).sum(axis=0) if run_snr.size else np.zeros(rows.size, int)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        snr = np.nanmean(run_snr, axis=0) if run_snr.size else np.full(rows.size, np.nan)
    return Scores(position, names, residual, z, z_pop, scale, run_z, n_rec.astype(np.int64),
                  snr, score, p_value, flagged, deciding.astype(np.int64),
                  np.where(deciding >= 0, seen, 0).astype(np.int64))


def naive_rms_zscore(runs: list[RunFeatures], spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The naive baseline: |z| of the band RMS against the run's mean and standard deviation,
    averaged over runs per position. Returns (positions, score)."""
    pos, union = _grid(runs, spacing_m)
    zs = []
    for run, p in zip(runs, pos, strict=True):
        rms = run.run.rms_vibration_m_s
        full = np.full(union.size, np.nan)
        sd = np.nanstd(rms)
        full[np.searchsorted(union, p)] = (rms - np.nanmean(rms)) / (sd if sd > 0 else 1.0)
        zs.append(full)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(np.stack(zs), axis=0) if zs else np.empty(0)
    return union, np.abs(mean)
