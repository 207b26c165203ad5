"""The HTML report of a speed study: the answer first, then the evidence."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import warnings as _warnings
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from railldv.config import RailLdvConfig
from railldv.errors import StoreError
from railldv.fileio import write_table
from railldv.provenance import package_version
from railldv.report.html import Report
from railldv.runs.warning_log import warning_lines
from railldv.studies.findings import study_findings
from railldv.studies.runner import StudyResult, paper_table1
from railldv.studies.settings import StudySettings
from railldv.viz import save_figure
from railldv.viz import study as plots


def _recommendation_sentence(result, settings: StudySettings) -> str:
    rec = result.recommendation
    if rec is None:
        return "No tuning sweeps were run."
    return (
        f"Recommended separation setting for this configuration: P = {rec.spike_percent:g} %, "
        f"p_A = {rec.ar_order} (mean of vibration and noise correlations {rec.score:.3f}, "
        f"{rec.cpu_time_s * 1e3:.2f} ms CPU per segment): the cheapest setting within "
        f"{rec.score_tolerance:g} of the best score among settings costing at most "
        f"{settings.cost_budget_factor:g}× the paper's P = 25 %, p_A = 20 "
        f"(score {rec.reference_score:.3f})."
    )


def _method_pivot(performance: pd.DataFrame, column: str) -> pd.DataFrame:
    pivot = performance.pivot(index="speed_kmh", columns="method", values=column)
    order = [m for m in ("separation", "robust", "raw", "direct", "median", "wavelet", "hampel")
             if m in pivot.columns]
    return pivot[order].reset_index()


#: Method names as the figures' legends give them.
METHOD_HEADERS = {"speed_kmh": "speed [km/h]", "separation": "railldv (Steps 1-3)",
                  "raw": "raw", "direct": "direct (Step 3 only)", "median": "median filter",
                  "wavelet": "wavelet denoising", "hampel": "Hampel filter"}

#: Per-speed summary: column, header (with unit), scale from the stored SI value.
SUMMARY_COLUMNS = (
    ("speed_kmh", "speed [km/h]", 1.0),
    ("rms_vibration_full_m_s_mean", "RMS sleeper response, mean [mm/s]", 1e3),
    ("rms_vibration_ldv_m_s_mean", "RMS LDV fragment, mean [mm/s]", 1e3),
    ("rms_noise_m_s_mean", "RMS speckle noise, mean [mm/s]", 1e3),
    ("snr_db_median", "true SNR, median [dB]", 1.0),
    ("snr_estimated_db_median", "estimated SNR, median [dB]", 1.0),
)

#: railldv beside the paper's Table 1, grouped by quantity (r: Pearson correlation).
COMPARISON_HEADERS = {"speed_kmh": "speed [km/h]"} | {
    f"{q}_corr_{part}": f"{q} r, {label}" for q in ("vibration", "noise")
    for part, label in (("mean", "railldv mean"), ("std", "railldv std"),
                        ("mean_paper", "paper mean"), ("std_paper", "paper std"),
                        ("delta", "railldv − paper"))}

TUNING_HEADERS = {"sweep": "sweep", "spike_percent": "P [%]", "ar_order": "p_A",
                  "vibration_corr_mean": "vibration r, mean", "noise_corr_mean": "noise r, mean",
                  "score": "score", "cpu_time_ms": "CPU per segment [ms]"}


def per_speed_table(summary: pd.DataFrame) -> pd.DataFrame:
    """The per-speed summary in the figures' units (mm/s, dB), headers with units."""
    return pd.DataFrame({header: summary[column] * scale
                         for column, header, scale in SUMMARY_COLUMNS})


def build_report(result, config: RailLdvConfig, settings: StudySettings) -> Report:
    """Assemble the study report (figures referenced relative to the report)."""
    report = Report(f"railldv speed study: {config.preset or 'custom'} configuration")
    findings = {f.label: f for f in study_findings(result, settings)}
    # the answer first: the speed and the separation setting together
    key = "; ".join(f"{f.label}: {f.text}" for f in (findings["optimal speed"],
                                                      findings["separation setting"]))
    report.paragraph(key[:1].upper() + key[1:] + ".", css_class="key")
    report.paragraph(_recommendation_sentence(result, settings))
    report.heading("Speed-dependent characteristics (Fig. 11a)")
    report.figure("snr_vs_speed.png", "RMS of full response, LDV fragment and speckle noise, "
                  "and SNR (true and estimated) against speed: mean ± std over sleepers.")
    shape = findings["SNR against speed"]
    report.paragraph(f"{shape.text[0].upper()}{shape.text[1:]} (the paper's simulation: "
                     "minimum near 4 km/h, maximum at 10–15 km/h).")
    if "speckle RMS against speed" in findings:
        report.paragraph(f"Speckle RMS against speed: "
                         f"{findings['speckle RMS against speed'].text}.")
    report.table(per_speed_table(result.snr_summary), caption="Per-speed summary",
                 float_format=".3g")
    report.heading("Separation performance (Table 1)")
    report.figure("table1.png", "Correlation of separated vibration and noise with the truth; "
                  "the paper's Table 1 dashed.")
    if not result.paper_comparison.empty:
        report.table(result.paper_comparison[list(COMPARISON_HEADERS)],
                     caption="railldv beside the paper's Table 1 (r: Pearson correlation with "
                             "the truth, mean and std over sleepers)",
                     headers=COMPARISON_HEADERS)
    report.table(_method_pivot(result.performance, "vibration_corr_mean"),
                 caption="Vibration correlation by method (mean over sleepers)",
                 headers=METHOD_HEADERS)
    report.table(_method_pivot(result.performance, "noise_corr_mean"),
                 caption="Noise correlation by method (mean over sleepers)",
                 headers=METHOD_HEADERS)
    if not result.tuning.empty:
        report.heading("Parameter tuning (Fig. 7)")
        report.figure("tuning.png", "Correlations, RMS errors and CPU time against P% and p_A.")
        tuning = result.tuning.assign(cpu_time_ms=result.tuning["cpu_time_s_mean"] * 1e3)
        report.table(tuning[list(TUNING_HEADERS)], caption="Tuning sweeps",
                     float_format=".4g", headers=TUNING_HEADERS)
    report.heading("Study settings")
    report.code(settings.model_dump_json(indent=2))
    return report


def write_study(result: StudyResult, config: RailLdvConfig, settings: StudySettings,
                out_dir: str | os.PathLike,
                warnings: Sequence[_warnings.WarningMessage | str] = ()) -> dict[str, Path]:
    """Write tables (CSV + Parquet), figures, config.toml, study.json and report.html.

    ``study.json`` (the study's log: version and ``warnings``) holds ``result.warnings``
    and ``warnings`` (captured while writing; the list may still grow while the figures
    are drawn, so it is read after them).
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StoreError(f"cannot create output folder {out}: {exc.strerror}") from None
    stage = Path(tempfile.mkdtemp(prefix=".study-", dir=out))
    try:
        meta = {"railldv_version": package_version(), "config_toml": config.to_toml(),
                "study_settings": settings.model_dump_json()}
        write_table(result.performance, stage, "separation_performance", meta)
        write_table(result.performance_rows, stage, "separation_per_sleeper", meta)
        if not result.tuning.empty:
            write_table(result.tuning, stage, "tuning", meta)
            save_figure(plots.plot_tuning(result.tuning), stage / "tuning.png", tight=True)
        snr_cols = ["speed_kmh", "sleeper", "rms_vibration_full_m_s", "rms_vibration_ldv_m_s",
                    "rms_noise_m_s", "snr_db", "snr_estimated_db", "seed", "n_samples"]
        write_table(result.snr[snr_cols], stage, "snr_vs_speed", meta)
        write_table(result.paper_comparison, stage, "table1_comparison", meta)
        save_figure(plots.plot_performance(result.performance, paper_table1()),
                    stage / "table1.png", tight=True)
        save_figure(plots.plot_speed_characteristics(result.snr, optimum=result.optimum),
                    stage / "snr_vs_speed.png", tight=True)
        (stage / "config.toml").write_text(
            f"# railldv {package_version()}: resolved configuration of this study\n"
            + config.to_toml(), encoding="utf-8")
        (stage / "study_settings.json").write_text(settings.model_dump_json(indent=2))
        log = {"railldv_version": package_version(),
               "warnings": warning_lines([*result.warnings, *warnings])}
        (stage / "study.json").write_text(json.dumps(log, indent=2) + "\n", encoding="utf-8")
        build_report(result, config, settings).write(stage / "report.html",
                                                     config_toml=config.to_toml())
        files = {}
        names = sorted(p.name for p in stage.iterdir())
        names.remove("report.html")
        for name in [*names, "report.html"]:  # the report last: present only when complete
            os.replace(stage / name, out / name)
            files[name] = out / name
        return files
    finally:
        shutil.rmtree(stage, ignore_errors=True)
