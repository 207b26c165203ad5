"""The HTML report of a speed study: the answer first, then the evidence."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pandas as pd

from railldv.config import RailLdvConfig
from railldv.errors import StoreError
from railldv.fileio import write_table
from railldv.provenance import package_version
from railldv.report.html import Report
from railldv.studies.runner import StudyResult, paper_table1
from railldv.studies.settings import StudySettings
from railldv.viz import save_figure
from railldv.viz import study as plots


def _optimum_sentence(result) -> str:

    opt = result.optimum
    band = (f"{opt.band_low_kmh:g}–{opt.band_high_kmh:g} km/h"
            if opt.band_low_kmh != opt.band_high_kmh else f"{opt.band_low_kmh:g} km/h")
    return (
        f"Highest median SNR at {opt.optimal_speed_kmh:g} km/h "
        f"({opt.median_snr_db:.1f} dB); {round(100 * opt.band_level)} % bootstrap "
        f"band over sleepers and seeds: {band}."
    )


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


def build_report(result, config: RailLdvConfig, settings: StudySettings) -> Report:
    """Assemble the study report (figures referenced relative to the report)."""
    report = Report(f"railldv speed study: {config.preset or 'custom'} configuration")
    report.paragraph(_optimum_sentence(result), css_class="key")
    report.paragraph(_recommendation_sentence(result, settings))
    report.heading("Speed-dependent characteristics (Fig. 11a)")
    report.figure("snr_vs_speed.png", "RMS of full response, LDV fragment and speckle noise, "
                  "and SNR (true and estimated) against speed: mean ± std over sleepers.")
    lin = result.noise_linearity
    if lin is not None:
        report.paragraph(
            f"Speckle-noise RMS against speed: linear fit R² = {lin.r2:.3f}, slope "
            f"{lin.slope * 1e3:.3f} mm/s per km/h. Median-SNR local minima at "
            f"{list(result.snr_extrema.minima_kmh) or 'none'} km/h, maxima at "
            f"{list(result.snr_extrema.maxima_kmh) or 'none'} km/h (the paper's simulation: "
            "minimum near 4 km/h, maximum at 10–15 km/h)."
        )
    report.table(result.snr_summary[["speed_kmh", "rms_vibration_full_mean",
                                     "rms_vibration_ldv_mean", "rms_noise_mean",
                                     "snr_db_median", "snr_db_estimated_median"]],
                 caption="Per-speed summary (RMS in m/s, SNR in dB)", float_format=".4g")
    report.heading("Separation performance (Table 1)")
    report.figure("table1.png", "Correlation of separated vibration and noise with the truth; "
                  "the paper's Table 1 dashed.")
    if not result.paper_comparison.empty:
        report.table(result.paper_comparison, caption="railldv beside the paper's Table 1")
    report.table(_method_pivot(result.performance, "vibration_corr_mean"),
                 caption="Vibration correlation by method (mean over sleepers)")
    report.table(_method_pivot(result.performance, "noise_corr_mean"),
                 caption="Noise correlation by method (mean over sleepers)")
    if not result.tuning.empty:
        report.heading("Parameter tuning (Fig. 7)")
        report.figure("tuning.png", "Correlations, RMS errors and CPU time against P% and p_A.")
        report.table(result.tuning[["sweep", "spike_percent", "ar_order",
                                    "vibration_corr_mean", "noise_corr_mean", "score",
                                    "cpu_time_s_mean"]], caption="Tuning sweeps",
                     float_format=".4g")
    report.heading("Study settings")
    report.code(settings.model_dump_json(indent=2))
    return report


def write_study(result: StudyResult, config: RailLdvConfig, settings: StudySettings,
                out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write tables (CSV + Parquet), figures, config.toml and report.html into ``out_dir``."""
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
        snr_cols = ["speed_kmh", "sleeper", "rms_vibration_full", "rms_vibration_ldv",
                    "rms_noise", "snr_db", "snr_db_estimated", "seed", "n_samples"]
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
