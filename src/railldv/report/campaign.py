"""The files of ``railldv campaign``: detection tables, a figure, the report (answer first)."""

from __future__ import annotations

import os
from pathlib import Path

from railldv.condition.campaign import CampaignResult
from railldv.config import RailLdvConfig
from railldv.fileio import write_table, write_text_atomic
from railldv.report.html import Report
from railldv.viz import save_figure
from railldv.viz.condition import plot_campaign


def best_setting(result: CampaignResult, kind: str) -> tuple[float, int, float, float] | None:
    """(speed, runs, AUC, recall) of the best detection of ``kind`` by our method."""
    det = result.detection
    part = det[(det["method"] == "condition") & (det["kind"] == kind)]
    if part.empty:
        return None
    best = part.sort_values(["auc", "top_k_recall", "n_runs", "speed_kmh"],
                            ascending=[False, False, True, True]).iloc[0]
    return (float(best["speed_kmh"]), int(best["n_runs"]), float(best["auc"]),
            float(best["top_k_recall"]))


def write_campaign(result: CampaignResult, config: RailLdvConfig,
                   out_dir: str | os.PathLike) -> dict[str, Path]:
    """detection.csv/.parquet, false_flags.csv/.parquet, campaign.png, report.html."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    meta = {"settings": result.settings.model_dump_json(), "config": config.to_toml()}
    paths = dict(write_table(result.detection, out, "detection", meta))
    paths.update({f"false_flags_{k}": v for k, v in
                  write_table(result.false_flags, out, "false_flags", meta).items()})
    paths["figure"] = Path(save_figure(plot_campaign(result.detection), out / "campaign.png"))
    write_text_atomic(out / "config.toml", config.to_toml())
    report = Report(f"railldv campaign: {config.preset or 'custom'} configuration")
    lines = []
    for kind in result.settings.kinds:
        best = best_setting(result, kind)
        if best is not None:
            speed, runs, auc, recall = best
            lines.append(f"{kind}: best at {speed:g} km/h with {runs} run"
                         f"{'s' if runs > 1 else ''} (AUC {auc:.2f}, top-k recall "
                         f"{recall:.2f})")
    report.paragraph("; ".join(lines) + ".", css_class="key")
    n_def = len(result.defects)
    report.paragraph(
        f"A simulated line of {result.settings.n_sleepers} sleepers with {n_def} injected "
        f"defects ({result.settings.defects_per_kind} of each kind), recorded "
        f"{result.settings.n_runs} time(s) at each speed, each recording processed as "
        "railldv process does and assessed as railldv assess does. AUC: probability that a "
        "defect scores above a sound sleeper (the sound sleepers beside a defect are not "
        f"counted); top-k recall: share of the defects among the {n_def} highest scores. "
        "With as few defects of a kind these are coarse (one defect is 1/n of the recall).")
    report.figure("campaign.png", "AUC and top-k recall against speed per defect kind; "
                  "dashed: the naive band-RMS z-score.")
    wide = result.detection.pivot_table(index=["kind", "speed_kmh", "n_runs"],
                                        columns="method", values=["auc", "top_k_recall"])
    wide.columns = [f"{a}_{b}" for a, b in wide.columns]
    report.table(wide.reset_index(), caption="Detection per defect kind, speed and runs")
    report.table(result.false_flags, caption="False flags (sound sleepers flagged) against "
                 "the rate the threshold promises", float_format=".4g")
    paths["report"] = report.write(out / "report.html", config_toml=config.to_toml())
    return paths
