"""Campaign study: how well are defects found, by speed and number of runs?

For the user's track and LDV (a configuration), a simulated line
(:mod:`railldv.synthetic.defects`: the track simulator with support scatter,
irregularity, injected defects; speckle noise, LDV body vibration, camera clocks) is
recorded ``n_runs`` times at each speed, each recording processed as ``railldv process``
does, and the first 1..n_runs recordings assessed (:func:`~railldv.condition.assess_runs`)
beside the naive band-RMS z-score. Detection quality per defect kind: ROC AUC and the
recall of the top k (k = the number of true defects), :mod:`~railldv.condition.evaluation`.

Everything expensive is cached in ``work_dir``: per speed the simulated templates, per
run the recording and its processed results; rerunning reuses them (a run's folder is
keyed by the line, speed and run seeds).
"""

from __future__ import annotations

import os
import pickle
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from railldv.condition.assess import assess_runs
from railldv.condition.evaluation import detection_table
from railldv.condition.inputs import load_store
from railldv.condition.settings import CampaignSettings, ConditionSettings
from railldv.config import RailLdvConfig
from railldv.fileio import atomic_path
from railldv.rng import generator

#: How the campaign processes its runs: the paper's offset weighting, whose nine segments
#: give each sleeper's spectrum more samples than the adaptive default (which keeps the
#: centre segment when the clocks are good); the detection evidence was measured with it.
CONDITION_PROCESSING = {"weighting": "paper"}


@dataclass(frozen=True, eq=False)
class CampaignResult:
    """Detection per (speed, runs, method, kind), false flags per (speed, runs), and the
    scores of every position (to pool lines)."""

    detection: pd.DataFrame
    false_flags: pd.DataFrame
    scores: pd.DataFrame
    defects: tuple[tuple[int, str], ...]
    settings: CampaignSettings


def place_defects(settings: CampaignSettings) -> tuple[tuple[int, str], ...]:
    """Defect positions (at least ``min_defect_spacing`` apart, 8 from the ends), kinds mixed."""
    settings.check_kinds()
    rng = generator(settings.line_seed, "campaign-defects")
    n_def = len(settings.kinds) * settings.defects_per_kind
    room = settings.n_sleepers - 16 - (n_def - 1) * settings.min_defect_spacing
    gaps = np.sort(rng.integers(0, room + 1, size=n_def))
    positions = 8 + gaps + np.arange(n_def) * settings.min_defect_spacing
    kinds = np.repeat(np.array(settings.kinds), settings.defects_per_kind)
    rng.shuffle(kinds)
    return tuple((int(p), str(k)) for p, k in zip(positions, kinds, strict=True))


def _cached(path: Path, make: Callable[[], object]) -> object:
    if path.is_file():
        with open(path, "rb") as f:
            return pickle.load(f)
    value = make()
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        pickle.dump(value, f)
    return value


def run_folders(config: RailLdvConfig, settings: CampaignSettings, work_dir: Path,
                progress: Callable[[str], None] | None = None) -> dict[float, list[Path]]:
    """Simulate, record and process every run (cached); the results folder of each."""
    from railldv.io import write_recording
    from railldv.runs.batch import process_recordings
    from railldv.synthetic.defects import DefectLine, defect_line_recording, line_templates

    line = DefectLine(n_sleepers=settings.n_sleepers, defects=place_defects(settings),
                      line_seed=settings.line_seed, void_gap_m=settings.void_gap_m)
    work_dir.mkdir(parents=True, exist_ok=True)
    out: dict[float, list[Path]] = {}
    for speed in settings.speeds_kmh:
        key = f"line{settings.line_seed}-n{settings.n_sleepers}-{speed:g}kmh"
        templates = None
        folders = []
        for r in range(settings.n_runs):
            seed = settings.run_seed + r
            folder = work_dir / f"{key}-run{seed}"
            if not (folder / "railldv.duckdb").is_file():
                if templates is None:
                    if progress:
                        progress(f"simulating the line at {speed:g} km/h")
                    templates = _cached(work_dir / f"{key}-templates.pkl",
                                        lambda s=speed: line_templates(config, line, s))
                if progress:
                    progress(f"run {r + 1} at {speed:g} km/h: recording and processing")
                rec = defect_line_recording(config, line, templates, speed, run_seed=seed,
                                            speed_factor=1.0 + r * settings.speed_step,
                                            recording_id=f"{key}-run{seed}")
                path = write_recording(work_dir / f"{key}-run{seed}.h5", rec)
                outcome = process_recordings([path], config, out_dir=folder,
                                             options=CONDITION_PROCESSING)[0]
                if outcome.status == "failed":
                    from railldv.errors import RailLdvError

                    raise RailLdvError(f"processing {path.name} failed: {outcome.message}")
                os.remove(path)  # the recording is large; its results are kept
            folders.append(folder)
        out[speed] = folders
    return out


def run_campaign(config: RailLdvConfig, settings: CampaignSettings, work_dir: str | os.PathLike,
                 condition: ConditionSettings | None = None,
                 progress: Callable[[str], None] | None = None) -> CampaignResult:
    """The whole campaign (see the module docstring)."""
    condition = condition or ConditionSettings()
    folders = run_folders(config, settings, Path(work_dir), progress)
    defects = place_defects(settings)
    kinds = np.array([""] * settings.n_sleepers, dtype=object)
    for s, k in defects:
        kinds[s] = k
    det_rows, ff_rows, score_frames = [], [], []
    for speed, dirs in folders.items():
        runs = [load_store(d)[0] for d in dirs]
        for n in range(1, len(runs) + 1):
            result = assess_runs(runs[:n], condition)
            # the simulated line's sleeper i sits at i x spacing
            pos = np.rint(result.table["chainage_m"].to_numpy()
                          / result.sleeper_spacing_m).astype(np.int64)
            inside = (pos >= 0) & (pos < settings.n_sleepers)
            kind_here = kinds[np.clip(pos, 0, settings.n_sleepers - 1)].astype(str)
            kind_here = np.where(inside, kind_here, "")
            for method, score in (("condition", result.table["anomaly_score"].to_numpy()),
                                  ("naive_rms", result.table["naive_rms_score"].to_numpy())):
                for row in detection_table(score, kind_here):
                    det_rows.append({"speed_kmh": speed, "n_runs": n, "method": method, **row})
            defect = kind_here != ""
            beside = np.zeros(defect.size, bool)
            beside[1:] |= defect[:-1]
            beside[:-1] |= defect[1:]
            beside &= ~defect
            sound = ~defect & ~beside  # the sleepers beside a defect are not counted
            flagged = result.table["flagged"].to_numpy()
            score_frames.append(pd.DataFrame({
                "line_seed": settings.line_seed, "speed_kmh": speed, "n_runs": n,
                "position": pos, "kind": kind_here,
                "anomaly_score": result.table["anomaly_score"].to_numpy(),
                "naive_rms_score": result.table["naive_rms_score"].to_numpy(),
                "flagged": flagged}))
            ff_rows.append({"speed_kmh": speed, "n_runs": n, "n_sound": int(sound.sum()),
                            "false_flags": int((flagged & sound).sum()),
                            "false_flag_rate": float((flagged & sound).sum() / sound.sum()),
                            "promised_rate": condition.false_flag_rate,
                            "flagged_beside_defects": int((flagged & beside).sum()),
                            "flagged_defects": int((flagged & defect).sum()),
                            "n_defects": int(defect.sum())})
    return CampaignResult(pd.DataFrame(det_rows), pd.DataFrame(ff_rows),
                          pd.concat(score_frames, ignore_index=True), defects, settings)
