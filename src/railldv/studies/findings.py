"""The headline of a speed study in words: one computation for the terminal and the report.

:func:`study_findings` turns a :class:`~railldv.studies.runner.StudyResult` into a few
:class:`Finding` s (a label and a sentence). ``railldv study`` prints them as its summary
table and the report shows the same sentences, so the two never disagree. The sentences
say how far each number can be trusted: an optimum at the edge of the tested speeds, a
bootstrap band of one speed, a line fitted through too few speeds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from railldv.studies import analysis

#: Fewest speeds for which a straight-line fit's R² says anything (two points fit exactly).
MIN_FIT_POINTS = 3


@dataclass(frozen=True)
class Finding:
    """One line of the study's answer: ``label`` (what) and ``text`` (the sentence)."""

    label: str
    text: str


def _speeds(values: Any) -> str:
    items = [f"{v:g}" for v in values]
    if len(items) <= 2:
        return " and ".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def _edge(speed: float, lo: float, hi: float) -> str:
    if lo == hi:
        return ""
    if speed == lo:
        return (f", the lowest speed tested: the optimum may lie below {lo:g} km/h "
                "(add lower --speeds)")
    if speed == hi:
        return (f", the highest speed tested: the optimum may lie above {hi:g} km/h "
                "(add higher --speeds)")
    return ""


def optimum_finding(optimum: analysis.OptimalSpeed, speeds: tuple[float, ...], *,
                    n_sleepers: int, n_seeds: int) -> Finding:
    """The optimal speed, where it sits among the tested speeds, and its bootstrap band."""
    lo, hi = min(speeds), max(speeds)
    best = optimum.optimal_speed_kmh
    level = round(100 * optimum.band_level)
    seeds = f"{n_seeds} seed" + ("s" if n_seeds != 1 else "")
    if optimum.band_low_kmh == optimum.band_high_kmh:
        share = round(100 * optimum.bootstrap_share_at_optimum)
        band = (f"the {level} % bootstrap band ({n_sleepers} sleepers × {seeds}) is "
                f"{optimum.band_low_kmh:g} km/h alone ({share} % of the resamples chose it): "
                "no other tested speed competes, so the optimum is known only to the spacing "
                "of the tested speeds")
    else:
        band = (f"{level} % bootstrap band {optimum.band_low_kmh:g}–{optimum.band_high_kmh:g} "
                f"km/h over {n_sleepers} sleepers × {seeds}")
    return Finding("optimal speed",
                   f"{best:g} km/h (median true SNR {optimum.median_snr_db:.1f} dB"
                   f"{_edge(best, lo, hi)}); {band}")


def snr_shape_finding(summary: Any) -> Finding:
    """The shape of the median SNR against speed: its dips, peaks and the best speed above
    the first dip, from one call of :func:`~railldv.studies.analysis.local_extrema`."""
    speeds = summary["speed_kmh"].to_numpy(float)
    values = summary["snr_db_median"].to_numpy(float)
    lo, hi = float(speeds.min()), float(speeds.max())
    span = f"{lo:g}–{hi:g} km/h"
    if speeds.size < 3:
        return Finding("SNR against speed", f"{speeds.size} speed(s) tested ({span}): too few "
                       "to find a dip or a peak (at least 3)")
    extrema = analysis.local_extrema(speeds, values)
    peak = analysis.recovery_peak(summary)
    minima = (f"local minimum at {_speeds(extrema.minima_kmh)} km/h" if extrema.minima_kmh
              else f"no local minimum in {span}")
    maxima = (f"local maximum at {_speeds(extrema.maxima_kmh)} km/h" if extrema.maxima_kmh
              else f"no local maximum in {span}")
    text = f"median true SNR: {minima}, {maxima}"
    if peak is not None:
        at_edge = " (the highest speed tested)" if peak.peak_kmh == hi else ""
        text += (f"; best above the first dip ({peak.minimum_kmh:g} km/h): "
                 f"{peak.peak_kmh:g} km/h{at_edge}, {peak.peak_db:.1f} dB")
    return Finding("SNR against speed", text)


def linearity_finding(fit: analysis.LinearFit | None) -> Finding | None:
    """The speckle RMS against speed as a line, with how many speeds it rests on."""
    if fit is None:
        return None
    slope = f"slope {fit.slope * 1e3:.3f} mm/s per km/h"
    if fit.n_points < MIN_FIT_POINTS:
        return Finding("speckle RMS against speed",
                       f"a line through {fit.n_points} speeds fits exactly ({slope}); R² says "
                       f"nothing with fewer than {MIN_FIT_POINTS} speeds")
    return Finding("speckle RMS against speed",
                   f"linear fit R² = {fit.r2:.3f} over {fit.n_points} speeds, {slope}")


def setting_finding(rec: analysis.Recommendation | None) -> Finding:
    """The recommended separation setting (Fig. 7)."""
    if rec is None:
        return Finding("separation setting", "no tuning sweeps were run")
    return Finding("separation setting",
                   f"P = {rec.spike_percent:g} %, p_A = {rec.ar_order} (score {rec.score:.3f}; "
                   f"the paper's P = 25 %, p_A = 20: {rec.reference_score:.3f})")


def study_findings(result: Any, settings: Any) -> tuple[Finding, ...]:
    """The answer of a study, in order: speed, setting, SNR shape, speckle linearity."""
    speeds = tuple(float(v) for v in result.snr_summary["speed_kmh"])
    found = [optimum_finding(result.optimum, speeds, n_sleepers=settings.n_sleepers,
                             n_seeds=settings.n_seeds),
             setting_finding(result.recommendation),
             snr_shape_finding(result.snr_summary)]
    line = linearity_finding(result.noise_linearity)
    if line is not None:
        found.append(line)
    return tuple(found)
