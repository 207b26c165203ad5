"""What the assessment reads: per-sleeper results of ``railldv process``, one run each.

A *run* is one processed recording. :func:`load_store` reads every recording of a
results folder (``DIR/railldv.duckdb`` and, per recording, its folder's
``spectral_features.parquet`` and ``passage_features.parquet`` if it has them).
Chainage: the ``chainage_m`` column of the sleepers table when it has one; otherwise
sleeper number x the sleeper spacing of the recording's stored configuration
(``track.sleeper_spacing_m``), counted from the first sleeper the camera saw, which is
what ``chainage_source`` then says.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from railldv.errors import StoreError
from railldv.results import QualityFlag, query

#: Quality flags that make a sleeper's result unusable for the condition.
UNUSABLE = QualityFlag.NO_RESULT | QualityFlag.SEPARATION_FAILED | QualityFlag.SPEED_JUMP


@dataclass(frozen=True, eq=False)
class RunResults:
    """One recording's usable per-sleeper results, ordered by chainage (SI, dB, Hz)."""

    recording_id: str
    sleeper: np.ndarray
    chainage_m: np.ndarray
    speed_kmh: np.ndarray
    rms_vibration_m_s: np.ndarray
    snr_db: np.ndarray
    dominant_frequency_hz: np.ndarray
    centroid_hz: np.ndarray  # NaN without spectral features
    band_db: np.ndarray  # (n, n_bands); (n, 0) without spectral features
    band_names: tuple[str, ...]
    sleeper_spacing_m: float
    chainage_source: str  # "chainage_m" or "sleeper x spacing"
    n_dropped: int  # rows left out (unusable flags)
    #: (n, n_bands) raw LDV levels over the pitch [dB re 1 (m/s)^2/Hz]; (n, 0) without
    ldv_db: np.ndarray | None = None
    #: (n, n_bands) force-normalised transfer levels [dB re 1 (m/s)/N]; (n, 0) without
    tf_db: np.ndarray | None = None
    #: (n, n_bands) raw LDV levels while the spot is on the sleeper, and on the ballast of
    #: its pitch [dB re 1 (m/s)^2/Hz]; (n, 0) without
    on_db: np.ndarray | None = None
    off_db: np.ndarray | None = None
    #: (n,) the LDV's mean velocity while the spot is on the sleeper (body-corrected) [m/s];
    #: None without
    on_mean_m_s: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.sleeper.size


def run_from_tables(sleepers: pd.DataFrame, spacing_m: float,
                    spectral: pd.DataFrame | None = None,
                    transfer: pd.DataFrame | None = None) -> RunResults:
    """A :class:`RunResults` from one recording's sleepers table (and spectral and
    transfer features)."""
    if sleepers.empty:
        raise StoreError("the recording has no sleeper rows")
    frame = sleepers
    for extra in (spectral, transfer):
        if extra is not None and not extra.empty:
            keep = [c for c in extra.columns if c not in ("recording_id",)]
            frame = frame.merge(extra[keep], on="sleeper", how="left")
    flags = frame["flags"].to_numpy(np.int64)
    rms = frame["rms_vibration_m_s"].to_numpy(float)
    ok = ((flags & int(UNUSABLE)) == 0) & np.isfinite(rms) & (rms > 0)
    # the column is there for every result since schema 2, NaN when the recording gave none
    given = (frame["chainage_m"].to_numpy(float) if "chainage_m" in frame.columns
             else np.full(len(frame), np.nan))
    if np.isfinite(given).any():
        chain = given
        source = "chainage_m"
    else:
        chain = frame["sleeper"].to_numpy(float) * spacing_m
        source = "sleeper x spacing"
    ok &= np.isfinite(chain)

    def bands(prefix: str) -> tuple[str, ...]:
        """The per-band level columns ``<prefix>_<lo>_<hi>hz_db``."""
        return tuple(c for c in frame.columns if c.startswith(prefix) and c.endswith("hz_db"))

    sub = frame[ok]
    order = np.argsort(chain[ok], kind="stable")

    def stack(names: tuple[str, ...]) -> np.ndarray:
        return (np.column_stack([col(b) for b in names]) if names
                else np.empty((order.size, 0)))

    def col(name: str) -> np.ndarray:
        if name not in sub.columns:
            return np.full(order.size, np.nan)
        return sub[name].to_numpy(float)[order]

    return RunResults(
        recording_id=str(frame["recording_id"].iloc[0]),
        sleeper=sub["sleeper"].to_numpy(np.int64)[order], chainage_m=chain[ok][order],
        speed_kmh=col("speed_kmh"), rms_vibration_m_s=col("rms_vibration_m_s"),
        snr_db=col("snr_db"), dominant_frequency_hz=col("dominant_frequency_hz"),
        centroid_hz=col("centroid_hz"),
        band_db=stack(bands("band_")), band_names=bands("band_"),
        sleeper_spacing_m=float(spacing_m), chainage_source=source,
        n_dropped=int((~ok).sum()), ldv_db=stack(bands("ldv_")), tf_db=stack(bands("tf_")),
        on_db=stack(bands("on_")), off_db=stack(bands("off_")),
        on_mean_m_s=(col("on_mean_velocity_m_s") if "on_mean_velocity_m_s" in sub.columns
                     else None))


def _spacing(config_toml: str, recording_id: str) -> float:
    try:
        return float(tomllib.loads(config_toml)["track"]["sleeper_spacing_m"])
    except (tomllib.TOMLDecodeError, KeyError, TypeError, ValueError):
        raise StoreError(f"recording {recording_id!r}: its stored configuration has no "
                         "track.sleeper_spacing_m; reprocess it with railldv process") from None


def load_store(folder: str | os.PathLike) -> list[RunResults]:
    """Every recording stored in ``folder`` (the ``--out`` of ``railldv process``)."""
    folder = Path(folder)
    db = folder / "railldv.duckdb"
    if not db.is_file():
        raise StoreError(f"{folder}: no results database railldv.duckdb; give a folder "
                         "written by railldv process --out")
    recordings = query(db, "SELECT recording_id, folder, config_toml FROM recordings "
                           "ORDER BY recording_id")
    rows = query(db, "SELECT * FROM sleepers ORDER BY recording_id, sleeper")
    runs = []
    for rec in recordings.itertuples(index=False):
        mine = rows[rows["recording_id"] == rec.recording_id]
        if mine.empty:
            continue
        runs.append(run_from_tables(mine, _spacing(rec.config_toml, rec.recording_id),
                                    _table(folder, rec.folder, "spectral_features"),
                                    _table(folder, rec.folder, "passage_features")))
    return runs


def _table(folder: Path, recording_folder: object, stem: str) -> pd.DataFrame | None:
    """``folder/<recording folder>/<stem>.parquet`` if the recording has it."""
    if not recording_folder:
        return None
    path = folder / str(recording_folder) / f"{stem}.parquet"
    return pd.read_parquet(path) if path.is_file() else None
