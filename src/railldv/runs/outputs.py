"""Everything a processed recording leaves on disk, in ``OUT/<folder>/``.

``<folder>`` (:func:`folder_name`) is a readable slug of the recording id plus 8 hex
digits of the SHA-256 of the exact id, so two ids never share a folder; it is kept in
the ``folder`` column of the ``recordings`` table.

========================== ===========================================================
``sleepers.parquet/.csv``  the per-sleeper table (:mod:`railldv.results.store`), ``run.json``
``spectral_features.*``     per sleeper: band levels and centroid over [f_L, f_H]
``passage_features.*``      per sleeper: raw LDV band levels over the pitch, on the sleeper
                           and on the ballast, and the force-normalised transfer function
                           (with a force proxy)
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

Every file is written into a staging folder first and published together with the
database rows (:mod:`railldv.runs.publish`), so a recording's folder and its rows always
belong to the same run.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import unicodedata
import warnings as _warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from railldv.errors import StoreError
from railldv.fileio import write_table, write_text_atomic
from railldv.processing.options import options_toml, run_config_toml
from railldv.processing.spectrum import feature_band_edges_hz, spectral_features
from railldv.provenance import package_version
from railldv.results import (
    ResultsDatabase,
    RunInfo,
    check_sleeper_table,
    run_info,
    store_rows,
    write_sleeper_files,
)
from railldv.results.schema import spectral_feature_table
from railldv.runs.publish import publish, recover, staged
from railldv.runs.warning_log import warning_lines

if TYPE_CHECKING:
    from railldv.processing.transfer import SleeperTransfer

ExtraOutputs = Callable[[Any, Path], dict[str, Path]]
"""``extras(result, folder) -> {name: path}``: more files (figures, a report) written into
the recording's folder before its database rows."""

_LEGACY_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
# Path-unsafe on some system: separators, Windows' reserved characters, controls.
_PATH_UNSAFE = re.compile(r'[\\/:*?"<>|\x00-\x1f\x7f]+')
_SLUG_CHARS = 60


def folder_name(recording_id: str) -> str:
    """``<slug>-<8 hex>``: the id (NFC, letters and digits of any script kept, path-unsafe
    characters and spaces replaced by ``_``, at most 60 characters) and a SHA-256 of the
    exact id."""
    text = unicodedata.normalize("NFC", recording_id)
    text = "".join(c if c.isalnum() or c in "._-" else "_" for c in _PATH_UNSAFE.sub("_", text))
    slug = re.sub(r"_+", "_", text)[:_SLUG_CHARS].strip("._") or "recording"
    digest = hashlib.sha256(recording_id.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    return f"{slug}-{digest}"


def recording_dir(out_dir: str | os.PathLike, recording_id: str) -> Path:
    """``out_dir/<folder_name(recording_id)>``: one folder per exact recording id."""
    return Path(out_dir) / folder_name(recording_id)


def legacy_recording_dir(out_dir: str | os.PathLike, recording_id: str) -> Path:
    """The folder railldv 0.1 used (not unique per id): found on rerun only."""
    name = _LEGACY_UNSAFE.sub("_", recording_id).strip("._") or "recording"
    return Path(out_dir) / name


def json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def clean_json(value: Any) -> Any:
    """NaN/inf to None so the JSON is standard."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: clean_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean_json(v) for v in value]
    return value


def run_message(result: Any, fingerprint: str | None) -> str:
    """The ``message`` of the ``recordings`` row: JSON with the file fingerprint and summary."""
    summary = result.summary
    return json.dumps(clean_json({
        "fingerprint": fingerprint, "mode": summary.mode,
        "body_correction": summary.body_correction.used,
        "weighting": summary.weighting,
        "sync": None if result.sync is None else result.sync.summary(),
        "separation_failures": summary.separation_failures,
    }), default=json_default)


def write_outputs(result: Any, out_dir: str | os.PathLike, *,
                  db_path: str | os.PathLike | None = None,
                  fingerprint: str | None = None,
                  extras: ExtraOutputs | None = None,
                  database: ResultsDatabase | None = None,
                  warnings: Sequence[_warnings.WarningMessage | str] = ()) -> dict[str, Path]:
    """Write every output of ``result`` into ``out_dir/<folder>/``; rows to the database.

    ``database`` (an open :class:`ResultsDatabase`) or ``db_path`` receives the rows.
    The files go to a staging folder and are published with the rows
    (:func:`railldv.runs.publish.publish`). ``warnings`` (captured while the recording
    was processed; the list may still grow while the figures are drawn) go into
    ``processing.json``.
    """
    if database is None and db_path is not None:
        with ResultsDatabase(db_path) as opened:
            return write_outputs(result, out_dir, fingerprint=fingerprint, extras=extras,
                                 database=opened, warnings=warnings)
    final = recording_dir(out_dir, result.recording_id)
    with staged(final) as staging:
        names = write_run_files(result, staging, fingerprint, extras, warnings)
        run = run_info(result.sleepers, source_path=result.source_path,
                       config_toml=run_config_toml(result.config, result.options),
                       message=run_message(result, fingerprint), folder=final.name)
        write_sleeper_files(staging, result.sleepers, run)
    store = None if database is None else (
        lambda before_commit: store_rows(database, result.sleepers, run, before_commit))
    publish(staging, final, store)
    return {"folder": final, **{k: final / v for k, v in names.items()},
            "sleepers": final / "sleepers.parquet"}


def spectral_table(result: Any) -> Any:
    """Band levels and centroid of each sleeper's spectrum over [f_L, f_H] (the condition
    features of ``railldv assess``)."""
    folded = getattr(result, "spectral_features", None)
    if folded is not None:  # streamed: folded per block, since its ``spectra`` is a strip
        return folded
    sep = result.config.separation
    edges = feature_band_edges_hz(sep.f_low_hz, sep.f_high_hz)
    levels, centroid = spectral_features(result.spectrum_freq_hz, result.spectra, edges)
    return spectral_feature_table(result.recording_id, result.sleepers["sleeper"].to_numpy(),
                                  edges, levels, centroid)


def passage_table(result: Any) -> Any:
    """Each sleeper's passage spectra over its pitch (:mod:`railldv.processing.transfer`):
    the raw LDV's level in the spectral bands and, where the recording has a force proxy
    (``/train/contact_force_n``), the force-normalised transfer function; None when the
    result keeps no prepared recording.

    Columns: ``recording_id``, ``sleeper``, ``passage_segments`` and per band
    ``ldv_<lo>_<hi>hz_db`` (dB re 1 (m/s)^2/Hz), ``on_<lo>_<hi>hz_db`` and
    ``off_<lo>_<hi>hz_db`` (the same quantity while the spot is on the sleeper, and on
    the ballast of its pitch, :mod:`railldv.processing.sleeper_levels`), with a force
    also ``tf_<lo>_<hi>hz_db`` (dB re 1 (m/s)/N), ``tf_<lo>_<hi>hz_coherence`` and
    ``tf_<lo>_<hi>hz_sigma_db`` (the level's 1-sigma from the coherence) and
    ``force_on_<lo>_<hi>hz_db`` (the force's level while the spot is on the sleeper,
    dB re 1 N^2/Hz)."""
    import pandas as pd

    prep = getattr(result, "prepared", None)
    if prep is None or len(prep.centre_times_s) == 0:
        return None
    rec = prep.recording
    sep = result.config.separation
    edges = feature_band_edges_hz(sep.f_low_hz, sep.f_high_hz)
    sleeper = result.sleepers["sleeper"].to_numpy(np.int64)
    ok = (sleeper >= 0) & (sleeper < len(prep.centre_times_s))
    idx = np.clip(sleeper, 0, len(prep.centre_times_s) - 1)
    centres = np.where(ok, np.asarray(prep.centre_times_s, float)[idx], np.nan)
    speeds = np.where(ok, np.asarray(prep.speeds_m_s, float)[idx], np.nan)
    levels = _passage_levels(rec, prep.body_correction, centres, speeds, edges)
    tf, on, off, force_on = levels.transfer, levels.on_db, levels.off_db, levels.force_on_db
    columns = {"recording_id": result.recording_id, "sleeper": sleeper,
               "passage_segments": tf.n_segments,
               "on_mean_velocity_m_s": levels.on_mean_m_s}
    for b in range(edges.size - 1):
        band = f"{edges[b]:.0f}_{edges[b + 1]:.0f}hz"
        columns[f"ldv_{band}_db"] = tf.ldv_db[:, b]
        columns[f"on_{band}_db"] = on[:, b]
        columns[f"off_{band}_db"] = off[:, b]
        if force_on is not None:
            columns[f"tf_{band}_db"] = tf.level_db[:, b]
            columns[f"tf_{band}_coherence"] = tf.coherence[:, b]
            columns[f"tf_{band}_sigma_db"] = tf.sigma_db[:, b]
            columns[f"force_on_{band}_db"] = force_on[:, b]
    # one frame from all the columns: inserting them one by one copies the frame's blocks
    # (a driver's memory per sleeper, tests/runs/test_driver_memory.py)
    return pd.DataFrame(columns)


@dataclass(frozen=True)
class _PassageLevels:
    """The per-sleeper passage features read from a recording's channels."""

    transfer: SleeperTransfer
    on_db: np.ndarray
    off_db: np.ndarray
    force_on_db: np.ndarray | None
    on_mean_m_s: np.ndarray


def _passage_levels(rec: Any, body_correction: bool, centres: np.ndarray,
                    speeds: np.ndarray, edges: np.ndarray) -> _PassageLevels:
    """The pitch spectra, the on-sleeper and ballast levels and the quasi-static velocity,
    each channel's file held open for all its per-sleeper reads (:func:`held_open`) and
    read in large blocks (:class:`~railldv.io.block_cache.BlockCache`)."""
    from railldv.io import held_open
    from railldv.io.block_cache import BlockCache
    from railldv.processing.quasi_static import body_velocity, sleeper_mean_velocity
    from railldv.processing.sleeper_levels import window_levels
    from railldv.processing.transfer import sleeper_transfer

    ldv, force = rec.ldv_velocity, rec.contact_force
    body = rec.body_acceleration if body_correction else None
    geometry = (rec.track.sleeper_width_m, rec.track.sleeper_spacing_m, edges)
    with contextlib.ExitStack() as stack:
        x = BlockCache(stack.enter_context(held_open(ldv.data)))
        f = None if force is None else BlockCache(stack.enter_context(held_open(force.data)))
        tf = sleeper_transfer(x, f, ldv.fs_hz, ldv.t0_s, centres, speeds,
                              rec.track.sleeper_spacing_m, edges)
        on, off = window_levels(x, ldv.fs_hz, ldv.t0_s, centres, speeds, *geometry)
        force_on = (None if f is None else
                    window_levels(f, force.fs_hz, force.t0_s, centres, speeds, *geometry)[0])
        body_grid = (None if body is None else
                     (*body_velocity(body.data, body.fs_hz), body.t0_s))
        on_mean = sleeper_mean_velocity(x, ldv.fs_hz, ldv.t0_s, centres, speeds,
                                        rec.track.sleeper_width_m, body_grid)
    return _PassageLevels(tf, on, off, force_on, on_mean)


def write_run_files(result: Any, folder: Path, fingerprint: str | None,
                    extras: ExtraOutputs | None,
                    warnings: Sequence[_warnings.WarningMessage | str]) -> dict[str, str]:
    """Every file but the sleeper tables and ``run.json``, into ``folder``; their names by
    key. ``result`` is a :class:`~railldv.processing.pipeline.RecordingResult` or a
    :class:`~railldv.runs.stream.StreamedResult`."""
    names = {"config": "config.toml", "process": "process.toml", "version": "VERSION"}
    write_text_atomic(folder / "config.toml", result.config.to_toml())
    write_text_atomic(folder / "process.toml", options_toml(result.options))
    write_text_atomic(folder / "VERSION", package_version() + "\n")
    write_table(spectral_table(result), folder, "spectral_features")
    names["spectral_features"] = "spectral_features.parquet"
    passage = passage_table(result)
    if passage is not None:
        write_table(passage, folder, "passage_features")
        names["passage_features"] = "passage_features.parquet"
    if result.trackside is not None:
        write_table(result.trackside, folder, "trackside")
        names["trackside"] = "trackside.parquet"
    if extras is not None:
        names.update({k: Path(p).name for k, p in extras(result, folder).items()})
    meta = {**result.summary.to_dict(), "railldv_version": package_version(),
            "source_path": str(result.source_path), "fingerprint": fingerprint,
            "warnings": warning_lines(warnings)}
    write_text_atomic(folder / "processing.json",
                      json.dumps(clean_json(meta), indent=2, default=json_default) + "\n")
    names["processing"] = "processing.json"
    return names


#: What :func:`save_results` writes into its folder (and may therefore replace).
_SAVED_FILES = frozenset({"sleepers.parquet", "sleepers.csv", "run.json"})


def save_results(frame: Any, *, out_dir: str | os.PathLike,
                 db_path: str | os.PathLike | None, source_path: str | os.PathLike,
                 config_toml: str, message: str = "") -> RunInfo:
    """Write one recording's sleeper table into ``out_dir`` (``sleepers.parquet``/``.csv``,
    ``run.json``) and, if ``db_path``, its database rows: published together.

    The files are staged beside ``out_dir`` and swapped in inside the rows' transaction
    (:func:`railldv.runs.publish.publish`): a failure at any point leaves the previous
    files and rows; what a killed call left is settled by the next one
    (:func:`railldv.runs.publish.recover`, before anything is written). ``out_dir`` is
    replaced as a whole, so it must hold nothing but these files (else
    :class:`~railldv.errors.StoreError`, nothing changed).
    """
    frame = check_sleeper_table(frame)
    final = Path(out_dir)
    _check_save_folder(final)
    run = run_info(frame, source_path=source_path, config_toml=config_toml, message=message)
    opened = contextlib.nullcontext() if db_path is None else ResultsDatabase(db_path)
    with opened as db:
        recover(final.parent, None if db is None else db.run_row)
        with staged(final) as staging:
            write_sleeper_files(staging, frame, run)
        store = None if db is None else (
            lambda before_commit: store_rows(db, frame, run, before_commit))
        publish(staging, final, store)
    return run


def _check_save_folder(final: Path) -> None:
    if final.exists() and not final.is_dir():
        raise StoreError(f"{final} is a file; give a folder for the result files")
    others = sorted(p.name for p in final.iterdir() if p.name not in _SAVED_FILES) \
        if final.is_dir() else []
    if others:
        raise StoreError(f"{final} holds other files ({', '.join(others[:3])}"
                         f"{', ...' if len(others) > 3 else ''}), which saving would replace; "
                         "give a folder of its own (nothing was changed)")
