"""``assess_runs``: recordings of one line -> one row per sleeper position, the ones to inspect.

Reads nothing and writes nothing (see :mod:`railldv.condition.inputs` for reading the
results store and :mod:`railldv.report.condition` for the files).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from railldv.condition.features import run_features
from railldv.condition.inputs import RunResults
from railldv.condition.reasons import reason
from railldv.condition.scores import Scores, mean_chainage, naive_rms_zscore, score_runs
from railldv.condition.settings import ConditionSettings
from railldv.errors import InvalidParameterError

#: A run whose sleeper spacing differs from the first run's by more than this share is
#: taken to be of another line and left out (with a note).
SPACING_TOLERANCE = 0.01

#: The leading columns of the condition table (the features' z and differences follow).
CONDITION_COLUMNS = ("chainage_m", "n_recordings", "anomaly_score", "p_value", "flagged",
                     "reason", "naive_rms_score", "snr_db", "vibration_uncertainty_db")


@dataclass(frozen=True, eq=False)
class Condition:
    """The assessment: ``table`` (one row per position, by chainage) and how it was made."""

    table: pd.DataFrame
    scores: Scores
    settings: ConditionSettings
    recording_ids: tuple[str, ...]
    sleeper_spacing_m: float
    chainage_source: str
    notes: tuple[str, ...]

    @property
    def flagged(self) -> pd.DataFrame:
        """Rows to inspect, most anomalous first."""
        rows = self.table[self.table["flagged"]]
        return rows.sort_values("anomaly_score", ascending=False)


def same_line(runs: list[RunResults]) -> tuple[list[RunResults], list[str]]:
    """The runs on the first run's line (same sleeper spacing), and notes on the others."""
    if not runs:
        raise InvalidParameterError("no recordings with usable sleeper results to assess")
    ref = runs[0].sleeper_spacing_m
    kept, notes = [], []
    for run in runs:
        if abs(run.sleeper_spacing_m / ref - 1) > SPACING_TOLERANCE:
            notes.append(f"{run.recording_id}: sleeper spacing {run.sleeper_spacing_m:g} m, "
                         f"not {ref:g} m like {runs[0].recording_id}: another line, left out")
        elif run.n == 0:
            notes.append(f"{run.recording_id}: no usable sleeper result, left out")
        else:
            kept.append(run)
    sources = {r.chainage_source for r in kept}
    if "sleeper x spacing" in sources:
        notes.append("chainage = sleeper number x sleeper spacing (the results have no "
                     "chainage_m column), counted from each recording's first sleeper")
    return kept, notes


def assess_runs(runs: list[RunResults], settings: ConditionSettings | None = None) -> Condition:
    """Score every sleeper position of ``runs`` (recordings of one line)."""
    settings = settings or ConditionSettings()
    kept, notes = same_line(list(runs))
    if not kept:
        raise InvalidParameterError("no recording left to assess: " + "; ".join(notes))
    spacing = kept[0].sleeper_spacing_m
    features = [run_features(r) for r in kept]
    scores = score_runs(features, settings, spacing)
    naive_pos, naive = naive_rms_zscore(features, spacing)
    table = condition_table(scores, mean_chainage(features, spacing), naive_pos, naive)
    return Condition(table, scores, settings, tuple(r.recording_id for r in kept), spacing,
                     ", ".join(sorted({r.chainage_source for r in kept})), tuple(notes))


def condition_table(scores: Scores, chainage_m: np.ndarray, naive_pos: np.ndarray,
                    naive: np.ndarray) -> pd.DataFrame:
    """The table of :class:`Condition` (see :data:`CONDITION_COLUMNS`)."""
    names = scores.feature_names
    n = scores.position.size
    reasons = [reason(names, scores.residual[i], scores.z[i],
                      float(scores.z_population[i, scores.deciding[i]])
                      if scores.deciding[i] >= 0 else float("nan"),
                      int(scores.seen[i]), int(scores.n_recordings[i]), float(scores.snr_db[i]),
                      int(scores.deciding[i])) for i in range(n)]
    vib = names.index("vibration_db") if "vibration_db" in names else None
    frame = pd.DataFrame({
        "chainage_m": chainage_m,
        "n_recordings": scores.n_recordings,
        "anomaly_score": scores.score,
        "p_value": scores.p_value,
        "flagged": scores.flagged,
        "reason": reasons,
        "naive_rms_score": np.interp(scores.position, naive_pos, naive) if n else naive,
        "snr_db": scores.snr_db,
        "vibration_uncertainty_db": scores.scale[:, vib] if vib is not None else np.nan,
    })
    for f, name in enumerate(names):
        frame[f"z_{name}"] = scores.z[:, f]
        frame[f"diff_{name}"] = scores.residual[:, f]
        frame[f"z_population_{name}"] = scores.z_population[:, f]
    return frame
