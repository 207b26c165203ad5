"""Everything a processed recording leaves on disk, in ``OUT/<recording_id>/``.

========================== ===========================================================
``sleepers.parquet/.csv``  the per-sleeper table (:mod:`railldv.results.store`), ``run.json``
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

The database rows are written last (:func:`railldv.results.store.save_results`), in one
transaction, so a recording whose row is present has all its files.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from railldv.fileio import write_table, write_text_atomic
from railldv.processing.options import options_toml, run_config_toml
from railldv.provenance import package_version
from railldv.results import save_results

ExtraOutputs = Callable[[Any, Path], dict[str, Path]]
"""``extras(result, folder) -> {name: path}``: more files (figures, a report) written into
the recording's folder before its database rows."""

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def recording_dir(out_dir: str | os.PathLike, recording_id: str) -> Path:
    """``out_dir/<recording_id>`` with characters unsafe in file names replaced by ``_``."""
    name = _UNSAFE.sub("_", recording_id).strip("._") or "recording"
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
        "weighting": summary.weighting, "sync": result.sync.summary(),
        "separation_failures": summary.separation_failures,
    }), default=json_default)


def write_outputs(result: Any, out_dir: str | os.PathLike, *,
                  db_path: str | os.PathLike | None = None,
                  fingerprint: str | None = None,
                  extras: ExtraOutputs | None = None) -> dict[str, Path]:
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
        write_table(result.trackside, folder, "trackside")
        paths["trackside"] = folder / "trackside.parquet"
    if extras is not None:
        paths.update(extras(result, folder))
    meta = {**result.summary.to_dict(), "railldv_version": package_version(),
            "source_path": str(result.source_path), "fingerprint": fingerprint}
    paths["processing"] = write_text_atomic(
        folder / "processing.json",
        json.dumps(clean_json(meta), indent=2, default=json_default) + "\n")
    save_results(result.sleepers, out_dir=folder, db_path=db_path,
                 source_path=result.source_path,
                 config_toml=run_config_toml(result.config, result.options),
                 message=run_message(result, fingerprint))
    paths["sleepers"] = folder / "sleepers.parquet"
    return paths
