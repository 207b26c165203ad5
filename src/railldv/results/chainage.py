"""Runs of one line side by side: sleeper results joined by their position on the line.

Two runs over the same track number their sleepers from wherever each run started,
and may travel in opposite directions; their ``chainage_m`` (from
``/camera/sleeper_chainage_m`` or the ``/track`` attrs ``chainage_start_m`` and
``direction``) says which sleeper is which. :func:`join_by_chainage` pairs each
sleeper of the first run with the sleeper of the second nearest in chainage, within
a tolerance; :func:`join_runs` does it for two recordings in a results database.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pandas as pd

from railldv.errors import StoreError

#: Default largest chainage difference of a pair [m]: under half a sleeper spacing.
DEFAULT_TOLERANCE_M = 0.25


def _located(frame: pd.DataFrame, name: str) -> pd.DataFrame:
    if "chainage_m" not in frame.columns:
        raise StoreError(f"{name}: results have no chainage_m column; reprocess them")
    out = frame[np.isfinite(frame["chainage_m"].to_numpy(float))]
    if out.empty:
        ids = ", ".join(map(str, frame["recording_id"].unique())) or "no rows"
        raise StoreError(f"{name} ({ids}): no sleeper has a chainage; give the recording "
                         "/camera/sleeper_chainage_m or /track attrs chainage_start_m and "
                         "direction, and process it again")
    return out.sort_values("chainage_m", kind="stable")


def join_by_chainage(first: pd.DataFrame, second: pd.DataFrame, *,
                     tolerance_m: float = DEFAULT_TOLERANCE_M,
                     suffixes: tuple[str, str] = ("_1", "_2")) -> pd.DataFrame:
    """Pair the sleepers of two runs by chainage; one row per pair, sorted by chainage.

    Every column but ``chainage_m`` appears twice, with ``suffixes``; ``chainage_m``
    is the first run's and ``chainage_difference_m`` the second's minus it. Sleepers
    without a partner within ``tolerance_m`` (outside the overlap) are left out, and
    each sleeper of the second run is used at most once (its nearest partner).
    """
    if not (math.isfinite(tolerance_m) and tolerance_m > 0):
        raise StoreError(f"tolerance_m must be finite and > 0, got {tolerance_m!r}")
    a = _located(first, "first run").add_suffix(suffixes[0])
    b = _located(second, "second run").add_suffix(suffixes[1])
    key_a, key_b = f"chainage_m{suffixes[0]}", f"chainage_m{suffixes[1]}"
    b = b.assign(_key=b[key_b].to_numpy(float))
    joined = pd.merge_asof(a.assign(_key=a[key_a].to_numpy(float)), b, on="_key",
                           direction="nearest", tolerance=tolerance_m)
    joined = joined[joined[key_b].notna()].copy()
    joined["chainage_difference_m"] = joined[key_b] - joined[key_a]
    # Keep one partner per second-run sleeper: the nearest.
    sleeper_b = f"sleeper{suffixes[1]}"
    order = joined["chainage_difference_m"].abs().argsort(kind="stable")
    joined = joined.iloc[order].drop_duplicates(subset=[sleeper_b], keep="first")
    joined = joined.drop(columns=["_key", key_b]).rename(columns={key_a: "chainage_m"})
    front = ["chainage_m", "chainage_difference_m"]
    joined = joined[front + [c for c in joined.columns if c not in front]]
    return joined.sort_values("chainage_m", kind="stable").reset_index(drop=True)


def join_runs(db_path: str | os.PathLike, first_id: str, second_id: str, *,
              tolerance_m: float = DEFAULT_TOLERANCE_M) -> pd.DataFrame:
    """:func:`join_by_chainage` of two recordings stored in the results database."""
    from railldv.results.store import read_sleepers

    frames = []
    for rid in (first_id, second_id):
        frame = read_sleepers(db_path, rid)
        if frame.empty:
            raise StoreError(f"{db_path}: no results for recording {rid!r}")
        frames.append(frame)
    return join_by_chainage(*frames, tolerance_m=tolerance_m)
