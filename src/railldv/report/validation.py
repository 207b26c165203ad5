"""Files of a validation run: tables, figures (Fig. 5 style), HTML report, config, version."""

from __future__ import annotations

import json
from pathlib import Path

from railldv.errors import StoreError
from railldv.fileio import write_table, write_text_atomic
from railldv.provenance import package_version
from railldv.report.html import Report
from railldv.validation.validate import ValidationResult
from railldv.viz import save_figure
from railldv.viz.validation import (
    noise_speeds,
    plot_noise_comparison,
    plot_vibration_comparison,
    vibration_speeds,
)

TABLE = "validation"


def _report(result: ValidationResult, out: Path, figures: list[tuple[Path, str]]) -> Report:
    rep = Report(f"Validation of the simulator against {result.recording_id}")
    s = result.summary()
    if result.message:
        rep.paragraph(result.message, css_class="note")
    parts = []
    if s["mean_abs_noise_std_deviation"] is not None:
        parts.append(f"speckle noise: mean |deviation| of standard deviations "
                     f"{100 * s['mean_abs_noise_std_deviation']:.1f} %, of mean spectra "
                     f"{100 * s['mean_abs_noise_spectrum_deviation']:.1f} % "
                     "(the paper: 8.4 % and 10.6 %)")
    if s["rms_ratio_geometric_mean"] is not None:
        parts.append(f"sleeper vibration: RMS ratio measured/simulated "
                     f"{s['rms_ratio_geometric_mean']:.3f} (geometric mean over speeds), mean "
                     f"spectral log deviation {s['mean_abs_spectral_log_deviation']:.3f}")
    rep.paragraph("; ".join(parts) or "nothing could be compared", css_class="key")
    rep.heading("Deviations per speed")
    rep.table(result.table, float_format=".4g")
    for path, caption in figures:
        rep.figure(path, caption, relative_to=out)
    rep.heading("Definitions")
    rep.paragraph("RMS ratio = RMS(trackside velocity) / RMS(simulated sleeper velocity) over "
                  "the same wheel-position window; spectral log deviation = mean over log "
                  "bands of |ln(B_meas/B_sim)|, log bias its signed mean; noise deviations = "
                  "(measured - simulated) / simulated of the standard deviation and of the "
                  "mean amplitude spectral density over the noise band. See "
                  "docs/validation.md.")
    return rep


def write_validation(result: ValidationResult, out_dir: str | Path, *,
                     force: bool = False) -> dict[str, Path]:
    """Write tables (CSV + Parquet), figures, report, config and version to ``out_dir``."""
    out = Path(out_dir)
    if (out / f"{TABLE}.csv").exists() and not force:
        raise StoreError(f"{out / (TABLE + '.csv')} exists; choose another --out folder or "
                         "pass --force to replace the validation results there")
    out.mkdir(parents=True, exist_ok=True)
    write_table(result.table, out, TABLE)
    write_table(result.bands(), out, f"{TABLE}_bands")
    figures = []
    for speeds, plot, name, caption in (
            (vibration_speeds, plot_vibration_comparison, "vibration.png",
             "Sleeper vibration, measured vs simulated (cf. Fig. 5a-b)"),
            (noise_speeds, plot_noise_comparison, "noise.png",
             "Speckle noise, measured vs simulated (cf. Fig. 5c-d)")):
        if speeds(result):  # nothing measured at any speed: no figure, no caption
            figures.append((save_figure(plot(result), out / name), caption))
    config_toml = result.config.to_toml()
    write_text_atomic(out / "config.toml", config_toml)
    write_text_atomic(out / "validation.toml", "[validation]\n" + "\n".join(
        f"{k} = {json.dumps(list(v) if isinstance(v, tuple) else v)}"
        for k, v in result.options.model_dump(exclude_none=True).items()) + "\n")
    write_text_atomic(out / "VERSION", package_version() + "\n")
    write_text_atomic(out / "validation.json", json.dumps(
        {**result.summary(), "railldv_version": package_version()}, indent=2) + "\n")
    _report(result, out, figures).write(out / "report.html", config_toml=config_toml)
    return {"table": out / f"{TABLE}.csv", "report": out / "report.html"}
