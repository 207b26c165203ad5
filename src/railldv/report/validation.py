"""Files of a validation run: tables, figures (Fig. 5 style), HTML report, config, version."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from railldv.errors import StoreError
from railldv.fileio import write_table, write_text_atomic
from railldv.provenance import package_version
from railldv.report.html import Report
from railldv.validation.validate import ValidationResult

TABLE = "validation"


def _rows_figure(shown: list, path: Path, draw_row) -> Path | None:
    """One row of two axes per entry of ``shown`` (time trace, spectrum), saved as PNG."""
    if not shown:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(shown), 2, figsize=(11, 3.2 * len(shown)), squeeze=False)
    for row, sp in zip(axes, shown, strict=True):
        draw_row(row, sp)
        row[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _vibration_figure(result: ValidationResult, path: Path) -> Path | None:
    lo, hi = result.options.resolved_band_hz(result.config)

    def draw(row, sp) -> None:
        for data, label in ((sp.vib_window_measured, "measured (trackside)"),
                            (sp.vib_window_simulated, "simulated")):
            row[0].plot(np.arange(data.size) / result.fs_hz, data * 1e3, lw=0.8, label=label)
        row[0].set(xlabel="time in window [s]", ylabel="velocity [mm/s]",
                   title=f"{sp.speed_kmh:.1f} km/h: sleeper velocity")
        keep = (sp.vib_freq_hz >= lo / 2) & (sp.vib_freq_hz <= hi * 1.5)
        row[1].semilogy(sp.vib_freq_hz[keep], sp.vib_measured[keep], lw=0.8, label="measured")
        row[1].semilogy(sp.vib_freq_hz[keep], sp.vib_simulated[keep], lw=0.8, label="simulated")
        row[1].axvspan(lo, hi, color="0.9", zorder=0)
        row[1].set(xlabel="frequency [Hz]", ylabel="ASD [m/s/√Hz]", title="spectrum (band shaded)")

    return _rows_figure([s for s in result.spectra if s.vib_measured is not None], path, draw)


def _noise_figure(result: ValidationResult, path: Path) -> Path | None:
    band = result.options.noise_band_hz

    def draw(row, sp) -> None:
        for data, label in ((sp.noise_example_measured, "separated from measurement"),
                            (sp.noise_example_simulated, "separated from simulation")):
            row[0].plot(np.arange(data.size) / result.fs_hz, data * 1e3, lw=0.6, label=label)
        row[0].set(xlabel="time in segment [s]", ylabel="noise [mm/s]",
                   title=f"{sp.speed_kmh:.1f} km/h: speckle noise (one segment)")
        keep = (sp.noise_freq_hz >= band[0]) & (sp.noise_freq_hz <= band[1])
        row[1].plot(sp.noise_freq_hz[keep], sp.noise_measured[keep], lw=0.8, label="measured")
        row[1].plot(sp.noise_freq_hz[keep], sp.noise_simulated[keep], lw=0.8, label="simulated")
        row[1].set(xlabel="frequency [Hz]", ylabel="mean ASD [m/s/√Hz]", title="mean spectrum")

    return _rows_figure([s for s in result.spectra if s.noise_measured is not None], path, draw)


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
    for fn, name, caption in ((_vibration_figure, "vibration.png",
                               "Sleeper vibration, measured vs simulated (cf. Fig. 5a-b)"),
                              (_noise_figure, "noise.png",
                               "Speckle noise, measured vs simulated (cf. Fig. 5c-d)")):
        got = fn(result, out / name)
        if got is not None:
            figures.append((got, caption))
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
