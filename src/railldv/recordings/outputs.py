"""Everything a processed recording leaves on disk, in ``OUT/<recording_id>/``.

========================== ===========================================================
``sleepers.parquet/.csv``  the per-sleeper table (:mod:`railldv.store`), ``run.json``
``trackside.parquet/.csv`` per instrumented sleeper: LDV-vs-trackside correlation (if any)
``speed_spectrum.png``     Fig. 9c-d: speed and spectrum strip of x1 per sleeper
``sleeper_details.png``    Fig. 10: lowest- and highest-speed sleepers in detail
``speed_boxplots.png``     Fig. 11b-c: RMS vibration, RMS noise, SNR per speed bin
``trackside.png``          Fig. 8-style comparison (if trackside accelerometers)
``report.html``            all of it with a summary, the flags and the configuration
``config.toml``            the resolved configuration (``railldv process --config`` it)
``process.toml``           the processing options that change results
``processing.json``        clock fit, body correction, mode, failures, version, timings
``VERSION``                the railldv version that wrote the folder
========================== ===========================================================

The database rows are written last (:func:`railldv.store.save_results`), in one
transaction, so a recording whose row is present has all its files.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railldv.fileio import atomic_path, write_text_atomic
from railldv.provenance import package_version
from railldv.recordings import figures
from railldv.recordings.blocks import separate_segment
from railldv.recordings.options import options_toml, run_config_toml
from railldv.recordings.quality import QualityFlag
from railldv.report import Report
from railldv.store import save_results

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def recording_dir(out_dir: str | os.PathLike, recording_id: str) -> Path:
    """``out_dir/<recording_id>`` with characters unsafe in file names replaced by ``_``."""
    name = _UNSAFE.sub("_", recording_id).strip("._") or "recording"
    return Path(out_dir) / name


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _clean(value: Any) -> Any:
    """NaN/inf to None so the JSON is standard."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def run_message(result: Any, fingerprint: str | None) -> str:
    """The ``message`` of the ``recordings`` row: JSON with the file fingerprint and summary."""
    meta = result.metadata
    return json.dumps(_clean({
        "fingerprint": fingerprint, "mode": meta["mode"],
        "body_correction": meta["body_correction"]["used"],
        "weighting": meta["weighting"], "sync": result.sync.summary(),
        "separation_failures": meta["separation_failures"],
    }), default=_json_default)


def detail_sleepers(sleepers: pd.DataFrame) -> list[int]:
    """The two sleepers of Fig. 10: lowest and highest speed among those with a result."""
    ok = sleepers[(sleepers["flags"].to_numpy() & int(QualityFlag.NO_RESULT)) == 0]
    if ok.empty:
        return []
    picks = [int(ok.loc[ok["speed_kmh"].idxmin(), "sleeper"]),
             int(ok.loc[ok["speed_kmh"].idxmax(), "sleeper"])]
    return list(dict.fromkeys(picks))


def _details(result: Any) -> list[dict[str, Any]]:
    out = []
    frame = result.sleepers.set_index("sleeper")
    for sleeper in detail_sleepers(result.sleepers):
        block = result.sleeper_block(sleeper)
        valid = np.flatnonzero(block.valid[0])
        k = int(valid[np.argmax(block.weights[0, valid])])
        try:
            sep, times = separate_segment(block, 0, k)
        except Exception as exc:  # a figure must not lose the results
            result.metadata.setdefault("figure_problems", []).append(
                f"sleeper {sleeper}: {type(exc).__name__}: {exc}")
            continue
        out.append({"sleeper": sleeper, "speed_kmh": float(frame.loc[sleeper, "speed_kmh"]),
                    "time_s": times, "separation": sep})
    return out


def _write_table(frame: pd.DataFrame, folder: Path, stem: str) -> None:
    with atomic_path(folder / f"{stem}.parquet") as tmp:
        frame.to_parquet(tmp, index=False)
    with atomic_path(folder / f"{stem}.csv") as tmp:
        frame.to_csv(tmp, index=False)


def write_figures(result: Any, folder: Path) -> dict[str, Path]:
    """The PNG figures of ``result`` in ``folder``."""
    sep = result.config.separation
    paths = {
        "speed_spectrum": figures.plot_speed_spectrum(
            result.sleepers, result.spectra, result.spectrum_freq_hz, sep.f_low_hz,
            sep.f_high_hz, folder / "speed_spectrum.png",
            title=f"{result.recording_id}: speed and spectrum of x1 per sleeper (cf. Fig. 9c-d)"),
        "speed_boxplots": figures.plot_speed_boxplots(
            result.sleepers, result.options.speed_bin_kmh, folder / "speed_boxplots.png"),
    }
    details = _details(result)
    if details:
        paths["sleeper_details"] = figures.plot_sleeper_details(
            details, folder / "sleeper_details.png")
    if result.trackside is not None:
        paths["trackside_figure"] = figures.plot_trackside(result.trackside,
                                                          folder / "trackside.png")
    return paths


def _bin_summary(result: Any) -> pd.DataFrame:
    rows = figures.usable_rows(result.sleepers)
    bins = figures.speed_bins(rows["speed_kmh"].to_numpy(), result.options.speed_bin_kmh)
    grouped = rows.assign(speed_bin_kmh=bins).groupby("speed_bin_kmh")
    return pd.DataFrame({
        "sleepers": grouped.size(),
        "median RMS vibration [mm/s]": grouped["rms_vibration"].median() * 1e3,
        "median RMS noise [mm/s]": grouped["rms_noise"].median() * 1e3,
        "median SNR [dB]": grouped["snr_db"].median(),
        "median dominant f [Hz]": grouped["dominant_frequency_hz"].median(),
    }).reset_index()


def _flag_counts(sleepers: pd.DataFrame) -> pd.DataFrame:
    bits = sleepers["flags"].to_numpy()
    return pd.DataFrame([{"flag": f.name, "sleepers": int(((bits & f.value) != 0).sum())}
                         for f in QualityFlag])


def write_report(result: Any, folder: Path, paths: dict[str, Path]) -> Path:
    """``report.html``: summary, figures, per-bin table, flags, metadata, configuration."""
    meta, frame = result.metadata, result.sleepers
    ok = figures.usable_rows(frame)
    report = Report(f"railldv process: {result.recording_id}")
    report.paragraph(
        f"{len(frame)} sleepers ({len(ok)} with a result and away from reference objects), "
        f"speed {frame['speed_kmh'].min():.1f}-{frame['speed_kmh'].max():.1f} km/h, median "
        f"SNR {ok['snr_db'].median():.1f} dB. {meta['mode']}; clocks: {result.sync.summary()}; "
        f"LDV body-vibration correction: {'on' if meta['body_correction']['used'] else 'off'}; "
        f"weighting: {meta['weighting']} ({meta['n_offsets']} segment(s) per sleeper).",
        css_class="key")
    captions = {
        "speed_spectrum": "Speed per sleeper and amplitude spectrum of the imputed signal x1 "
                          "(dashed: f_L, f_H; dots: dominant frequency) (cf. Fig. 9c-d).",
        "sleeper_details": "The lowest- and highest-speed sleepers: raw, imputed, vibration and "
                           "noise of the highest-weight segment (cf. Fig. 10).",
        "speed_boxplots": "RMS vibration, RMS noise and SNR per speed bin, sleepers near "
                          "reference objects left out (cf. Fig. 11b-c).",
        "trackside_figure": "LDV-separated vibration against trackside velocity (cf. Fig. 8).",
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
    report.code(json.dumps(_clean(meta), indent=2, default=_json_default))
    report.code(options_toml(result.options))
    return report.write(folder / "report.html", config_toml=result.config.to_toml())


def write_outputs(result: Any, out_dir: str | os.PathLike, *,
                  db_path: str | os.PathLike | None = None,
                  fingerprint: str | None = None) -> dict[str, Path]:
    """Write every output of ``result`` into ``out_dir/<recording_id>/``; rows to ``db_path``.

    Files first, the database rows last (one transaction), so a row in the
    ``recordings`` table means the folder is complete.
    """
    folder = recording_dir(out_dir, result.recording_id)
    folder.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {"folder": folder}
    paths["config"] = write_text_atomic(folder / "config.toml", result.config.to_toml())
    paths["process"] = write_text_atomic(folder / "process.toml", options_toml(result.options))
    paths["version"] = write_text_atomic(folder / "VERSION", package_version() + "\n")
    if result.trackside is not None:
        _write_table(result.trackside, folder, "trackside")
        paths["trackside"] = folder / "trackside.parquet"
    paths.update(write_figures(result, folder))
    paths["report"] = write_report(result, folder, paths)
    meta = {**result.metadata, "railldv_version": package_version(),
            "source_path": str(result.source_path), "fingerprint": fingerprint}
    paths["processing"] = write_text_atomic(
        folder / "processing.json",
        json.dumps(_clean(meta), indent=2, default=_json_default) + "\n")
    save_results(result.sleepers, out_dir=folder, db_path=db_path,
                 source_path=result.source_path,
                 config_toml=run_config_toml(result.config, result.options),
                 message=run_message(result, fingerprint))
    paths["sleepers"] = folder / "sleepers.parquet"
    return paths
