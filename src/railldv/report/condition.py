"""The files of ``railldv assess``: the condition table, figures and a report that starts with
the sleepers to inspect."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from railldv.condition.assess import Condition
from railldv.fileio import write_table
from railldv.provenance import package_version
from railldv.report.html import Report
from railldv.results.store import store_condition
from railldv.viz import save_figure
from railldv.viz.condition import (
    plot_condition_line,
    plot_flagged_features,
    score_threshold,
)

#: Columns of the inspection list at the top of the report.
INSPECT_COLUMNS = ("chainage_m", "anomaly_score", "p_value", "n_recordings", "reason")


def n_scored(condition: Condition) -> int:
    """Features in the score (the threshold depends on their number)."""
    return sum(condition.settings.scored_mask(tuple(condition.scores.feature_names)))


def write_condition(condition: Condition, out_dir: str | os.PathLike,
                    databases: list[Path] | None = None) -> dict[str, Path]:
    """condition.csv/.parquet, figures, report.html in ``out_dir``; the ``condition`` table
    into each of ``databases``. Returns the paths by name."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    meta = {"railldv_version": package_version(),
            "settings": condition.settings.model_dump_json(),
            "recordings": ",".join(condition.recording_ids)}
    paths = dict(write_table(condition.table, out, "condition", meta))
    threshold = score_threshold(condition.settings.false_flag_rate)
    line_png = save_figure(plot_condition_line(condition.table, threshold),
                           out / "condition_line.png")
    # the figure picks the bar and shape features from the scored ones itself
    features_png = save_figure(plot_flagged_features(condition.table,
                                                     tuple(condition.scores.feature_names),
                                                     neighbours=condition.settings.neighbours),
                               out / "flagged_features.png")
    paths.update({"line_figure": Path(line_png), "features_figure": Path(features_png)})
    for db in databases or []:
        store_condition(db, condition.table)
    paths["report"] = build_report(condition, threshold).write(out / "report.html")
    return paths


def _located(frame: pd.DataFrame) -> pd.DataFrame:
    """The rows with the chainage written to the centimetre (not to 3 significant digits)."""
    out = frame.reset_index(drop=True).copy()
    out["chainage_m"] = [f"{x:.2f}" for x in out["chainage_m"]]
    return out


def build_report(condition: Condition, threshold: float) -> Report:
    """The report: the sleepers to inspect first, then how sure, then the evidence."""
    table = condition.table
    flagged = condition.flagged
    report = Report("railldv assess: sleepers to inspect")
    runs = len(condition.recording_ids)
    if flagged.empty:
        report.paragraph(
            f"No sleeper to inspect: none of the {len(table)} sleeper positions "
            f"({runs} recording{'s' if runs != 1 else ''}) stands out at the false-flag rate "
            f"{condition.settings.false_flag_rate:g}.", css_class="key")
    else:
        report.paragraph(
            f"{len(flagged)} sleeper{'s' if len(flagged) != 1 else ''} to inspect out of "
            f"{len(table)} positions ({runs} recording{'s' if runs != 1 else ''}), most "
            f"anomalous first. On sound track about {condition.settings.false_flag_rate:g} "
            f"of the positions, {condition.settings.false_flag_rate * len(table):.1f} here, "
            "would be flagged by chance.", css_class="key")
        report.table(_located(flagged[list(INSPECT_COLUMNS)]),
                     caption="Sleepers to inspect (chainage in m; score in sigma; the "
                             "reason in the units of the track)", float_format=".3g")
    report.heading("How sure")
    report.paragraph(
        f"A sleeper is flagged when its p-value is below "
        f"{condition.settings.false_flag_rate:g} (score above {threshold:.2f} sigma; the "
        f"largest |z| of {n_scored(condition)} features, Sidak-corrected, written as the |z| "
        "of one normal variable with the same p-value). Each feature is compared "
        f"with the median of the {condition.settings.neighbours} sleepers on each side "
        f"(the {condition.settings.skip_adjacent} nearest left out) and scaled by the "
        "scatter of sleepers measured as well (SNR, number of runs): a sleeper measured at "
        "low SNR needs a larger difference to be flagged. Median 1-sigma uncertainty of the "
        f"vibration level: {table['vibration_uncertainty_db'].median():.1f} dB.")
    for note in condition.notes:
        report.paragraph(note, css_class="note")
    report.heading("Along the line")
    report.figure("condition_line.png", "Anomaly score against chainage, flagged sleepers "
                  "in red; the naive band-RMS |z| in grey for comparison.")
    report.figure("flagged_features.png", "Features of the most anomalous flagged sleepers "
                  "(red) beside their neighbours (grey), as differences to the "
                  "neighbourhood median.")
    report.heading("Recordings")
    report.table(pd.DataFrame({"recording_id": list(condition.recording_ids)}),
                 caption=f"Chainage: {condition.chainage_source}")
    top = table.nlargest(min(20, len(table)), "anomaly_score")
    report.heading("Highest scores")
    report.table(_located(top[[*list(INSPECT_COLUMNS), "naive_rms_score", "snr_db"]]),
                 caption="The 20 highest anomaly scores, flagged or not", float_format=".3g")
    return report
