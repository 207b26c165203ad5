"""The figures and ``report.html`` of a processed recording (``railldv process``).

:func:`write_figures_and_report` is the ``extras`` writer of
:func:`railldv.runs.outputs.write_outputs`: it runs in the recording's folder before the
database rows are written, so a stored row means the report is there too.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railldv.processing.blocks import separate_segment
from railldv.processing.options import options_toml
from railldv.processing.summary import headline
from railldv.report.html import Report
from railldv.results import QualityFlag
from railldv.runs.outputs import clean_json, json_default
from railldv.viz import recording as figures
from railldv.viz import save_figure


def detail_sleepers(sleepers: pd.DataFrame) -> list[int]:
    """The two sleepers of Fig. 10: lowest and highest speed among those with a result."""
    ok = sleepers[(sleepers["flags"].to_numpy() & int(QualityFlag.NO_RESULT)) == 0]
    if ok.empty:
        return []
    picks = [int(ok.loc[ok["speed_kmh"].idxmin(), "sleeper"]),
             int(ok.loc[ok["speed_kmh"].idxmax(), "sleeper"])]
    return list(dict.fromkeys(picks))


def _details(result: Any, problems: list[str]) -> list[dict[str, Any]]:
    """The Fig. 10 sleepers re-separated; a failure is noted in ``problems``, not raised."""
    out = []
    frame = result.sleepers.set_index("sleeper")
    for sleeper in detail_sleepers(result.sleepers):
        block = result.sleeper_block(sleeper)
        valid = np.flatnonzero(block.valid[0])
        k = int(valid[np.argmax(block.weights[0, valid])])
        try:
            sep, times = separate_segment(block, 0, k)
        except Exception as exc:  # a figure must not lose the results
            problems.append(f"sleeper {sleeper}: {type(exc).__name__}: {exc}")
            continue
        out.append({"sleeper": sleeper, "speed_kmh": float(frame.loc[sleeper, "speed_kmh"]),
                    "time_s": times, "separation": sep})
    return out


def write_figures(result: Any, folder: Path, problems: list[str]) -> dict[str, Path]:
    """The PNG figures of ``result`` in ``folder`` (what could not be drawn goes to
    ``problems``). Figures laid out by ``tight_layout`` are saved at their own size; only
    the speed-spectrum figure, whose colour bar spans two axes, is cropped tight (a crop
    draws the figure twice)."""
    def save(fig, name: str, tight: bool = False) -> Path:
        return save_figure(fig, folder / name, tight=tight)

    sep = result.config.separation
    paths = {
        "speed_spectrum": save(figures.plot_speed_spectrum(
            result.sleepers, result.spectra, result.spectrum_freq_hz, sep.f_low_hz,
            sep.f_high_hz,
            title=f"{result.recording_id}: speed and spectrum of x1 per sleeper (cf. Fig. 9c-d)"),
            "speed_spectrum.png", tight=True),
        "speed_boxplots": save(figures.plot_speed_boxplots(
            result.sleepers, result.options.speed_bin_kmh), "speed_boxplots.png"),
        "along_line": save(figures.plot_along_line(
            result.sleepers, title=f"{result.recording_id}: SNR and centre uncertainty along "
                                   "the line"), "along_line.png"),
    }
    details = _details(result, problems)
    if details:
        paths["sleeper_details"] = save(figures.plot_sleeper_details(details),
                                        "sleeper_details.png")
    if result.trackside is not None:
        paths["trackside_figure"] = save(figures.plot_trackside(result.trackside),
                                         "trackside.png")
    return paths


def _bin_summary(result: Any) -> pd.DataFrame:
    rows = figures.usable_rows(result.sleepers)
    bins = figures.speed_bins(rows["speed_kmh"].to_numpy(), result.options.speed_bin_kmh)
    grouped = rows.assign(speed_bin_kmh=bins).groupby("speed_bin_kmh")
    return pd.DataFrame({
        "sleepers in the statistics": grouped.size(),
        "median RMS vibration [mm/s]": grouped["rms_vibration_m_s"].median() * 1e3,
        "median RMS noise [mm/s]": grouped["rms_noise_m_s"].median() * 1e3,
        "median SNR [dB]": grouped["snr_db"].median(),
        "median dominant f [Hz]": grouped["dominant_frequency_hz"].median(),
    }).reset_index().rename(columns={"speed_bin_kmh": "speed bin centre [km/h]"})


def _flag_counts(sleepers: pd.DataFrame) -> pd.DataFrame:
    bits = sleepers["flags"].to_numpy()
    return pd.DataFrame([{"flag": f.name, "sleepers": int(((bits & f.value) != 0).sum())}
                         for f in QualityFlag])


def _where(frame: pd.DataFrame) -> str:
    """Where the run lies on the line, in words."""
    chainage = frame["chainage_m"].to_numpy(float)
    if not (chainage.size and np.all(np.isfinite(chainage))):
        return "No chainage given: sleepers are numbered along the run."
    return (f"Line position: chainage {chainage[0] / 1e3:.3f} km (first sleeper) to "
            f"{chainage[-1] / 1e3:.3f} km (last).")


def _clocks(result: Any) -> str:
    clocks = ("one clock (no camera)" if result.sync is None else result.sync.summary())
    passages, side = result.summary.passages, result.summary.trackside.note
    clocks = clocks if passages is None else f"{clocks}; {passages.line()}"
    return clocks if side is None else f"{clocks}; {side}"


def write_report(result: Any, folder: Path, paths: dict[str, Path],
                 problems: list[str] = ()) -> Path:
    """``report.html``: summary, figures, per-bin table, flags, metadata, configuration."""
    summary, frame = result.summary, result.sleepers
    report = Report(f"railldv process: {result.recording_id}")
    line = headline(frame).text()
    report.paragraph(
        f"{line[:1].upper()}{line[1:]}. {summary.mode}; clocks: {_clocks(result)}; "
        f"LDV body-vibration correction: {'on' if summary.body_correction.used else 'off'}; "
        f"weighting: {summary.weighting} ({summary.n_offsets} segment(s) per sleeper at most, "
        f"median {frame['n_segments'].median():g} used; median weight width "
        f"{frame['weight_width_m'].median() * 1e3:.1f} mm, centre uncertainty "
        f"{frame['position_uncertainty_m'].median() * 1e3:.1f} mm). {_where(frame)}",
        css_class="key")
    captions = {
        "speed_spectrum": "Speed per sleeper and amplitude spectrum of the imputed signal x1 "
                          "(dashed: f_L, f_H; dots: dominant frequency) (cf. Fig. 9c-d).",
        "sleeper_details": "The lowest- and highest-speed sleepers: raw, imputed, vibration and "
                           "noise of the highest-weight segment (cf. Fig. 10).",
        "speed_boxplots": "RMS vibration, RMS noise and SNR per speed bin, sleepers near "
                          "reference objects left out (cf. Fig. 11b-c).",
        "trackside_figure": "LDV-separated vibration against trackside velocity (cf. Fig. 8).",
        "along_line": "SNR per sleeper along the line, and the position uncertainty of each "
                      "sleeper centre with the width of the offset weights used.",
    }
    report.heading("Figures")
    for key, caption in captions.items():
        if key in paths:
            report.figure(paths[key], caption, relative_to=folder)
    report.heading("Per speed bin")
    report.table(_bin_summary(result), float_format=".3g")
    if result.trackside is not None:
        report.heading("Trackside comparison")
        report.table(result.trackside.drop(columns=["recording_id"]), float_format=".3g")
    report.heading("Quality flags")
    report.table(_flag_counts(frame))
    report.heading("Processing")
    if problems:
        report.paragraph("Figures that could not be drawn: " + "; ".join(problems))
    report.code(json.dumps(clean_json(summary.to_dict()), indent=2, default=json_default))
    report.code(options_toml(result.options))
    return report.write(folder / "report.html", config_toml=result.config.to_toml())


def write_figures_and_report(result: Any, folder: Path) -> dict[str, Path]:
    """The PNG figures and ``report.html`` of ``result`` in ``folder``."""
    problems: list[str] = []
    paths = write_figures(result, folder, problems)
    paths["report"] = write_report(result, folder, paths, problems)
    return paths
