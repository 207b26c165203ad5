"""Detection evidence of ``railldv assess`` (issue 17): simulated lines with injected defects.

Runs the campaign study (:func:`railldv.condition.campaign.run_campaign`) on the
``ballasted`` preset: a line of 240 sleepers with 5 defects of each kind, recorded twice at
10, 20 and 30 km/h (seed 100), three more at 20 km/h (seeds 300, 500 and 700), and a line
of the same length without defects but one void (seed 200: false flags). None of these
seeds was used while developing the method (that used seeds 1, 2 and 4); 500 was first run
for the evidence of the on-sleeper level, after its choice, 700 for the evidence of the
quasi-static velocity, after its choice.
Simulations, recordings and processed results are cached in --work (default
/tmp/railldv-condition-evidence); the tables go to --out as CSV and Markdown.

Each line is assessed with every scoring of :data:`SCORINGS` (the default; the passage
and on-sleeper levels, the default before), from the same processed runs, beside the
naive z-score.

    PYTHONPATH=src python tools/condition_evidence.py [--work DIR] [--out DIR] [--quick]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from railldv.condition.campaign import run_campaign
from railldv.condition.evaluation import detection_table
from railldv.condition.settings import CampaignSettings, ConditionSettings
from railldv.config import load_config

#: Scorings compared on the same processed runs (name -> settings).
SCORINGS = {
    "default": ConditionSettings(),
    "levels": ConditionSettings(scored=("passage_db", "sleeper_db")),
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--work", type=Path, default=Path("/tmp/railldv-condition-evidence"))
    parser.add_argument("--out", type=Path, default=Path("condition-evidence"))
    parser.add_argument("--quick", action="store_true", help="60 sleepers, one speed")
    args = parser.parse_args()
    config = load_config("ballasted")
    if args.quick:
        lines = {"defects": CampaignSettings(speeds_kmh=(20.0,), n_sleepers=60,
                                             defects_per_kind=1, line_seed=100)}
    else:
        lines = {
            "defects": CampaignSettings(n_sleepers=240, defects_per_kind=5, line_seed=100),
            "defects-b": CampaignSettings(n_sleepers=240, defects_per_kind=5, line_seed=300,
                                          speeds_kmh=(20.0,)),
            "sound": CampaignSettings(n_sleepers=240, speeds_kmh=(20.0,), defects_per_kind=1,
                                      kinds=("void",), line_seed=200),
            "defects-c": CampaignSettings(n_sleepers=240, defects_per_kind=5, line_seed=500,
                                          speeds_kmh=(20.0,)),
            "defects-d": CampaignSettings(n_sleepers=240, defects_per_kind=5, line_seed=700,
                                          speeds_kmh=(20.0,)),
        }
    args.out.mkdir(parents=True, exist_ok=True)
    pooled: dict[str, list[pd.DataFrame]] = {scoring: [] for scoring in SCORINGS}
    for name, settings in lines.items():
        t0 = time.process_time()
        results = {scoring: run_campaign(
            config, settings, args.work, condition=condition,
            progress=lambda text, n=name: print(f"[{n}] {text}", flush=True))
            for scoring, condition in SCORINGS.items()}
        print(f"[{name}] CPU {time.process_time() - t0:.0f} s")
        det = pd.concat([_tagged(r.detection, scoring) for scoring, r in results.items()],
                        ignore_index=True)
        det = det[(det["scoring"] == "default") | (det["method"] != "naive_rms")]
        ff = pd.concat([r.false_flags.assign(scoring=scoring)
                        for scoring, r in results.items()], ignore_index=True)
        det.to_csv(args.out / f"{name}-detection.csv", index=False)
        ff.to_csv(args.out / f"{name}-false-flags.csv", index=False)
        wide = det.pivot_table(index=["kind", "speed_kmh", "n_runs"], columns="method",
                               values=["auc", "top_k_recall", "kind_top_k_recall"]).round(3)
        text = wide.to_string() + "\n\n" + ff.to_string(index=False) + "\n"
        (args.out / f"{name}.md").write_text(text)
        print(text)
        if name.startswith("defects"):
            for scoring, result in results.items():
                pooled[scoring].append(result.scores)
    for scoring, frames in pooled.items():
        if len(frames) < 2:
            continue
        tag = "" if scoring == "default" else f"-{scoring}"
        _pool(pd.concat(frames, ignore_index=True), args.out, f"pooled{tag}")
        seen = [f for f in frames if f["line_seed"].iloc[0] in (100, 300)]
        if len(seen) == 2:
            _pool(pd.concat(seen, ignore_index=True), args.out, f"pooled-100-300{tag}")


def _tagged(detection: pd.DataFrame, scoring: str) -> pd.DataFrame:
    """The condition rows named after their scoring ("condition[previous]")."""
    out = detection.assign(scoring=scoring)
    cond = out["method"] == "condition"
    out.loc[cond, "method"] = f"condition[{scoring}]"
    return out


def _pool(scores: pd.DataFrame, out: Path, name: str) -> None:
    """Detection at the speeds every defect line has, the lines' positions pooled."""
    common = set.intersection(*(set(g["speed_kmh"]) for _, g in scores.groupby("line_seed")))
    rows = []
    for (speed, n_runs), part in scores[scores["speed_kmh"].isin(common)].groupby(
            ["speed_kmh", "n_runs"]):
        for method in ("anomaly_score", "naive_rms_score"):
            # positions beside a defect are left out within each line
            kinds = np.concatenate([
                _mask_adjacent(g["kind"].to_numpy()) for _, g in part.groupby("line_seed")])
            score = np.concatenate([g[method].to_numpy() for _, g in part.groupby("line_seed")])
            for row in detection_table(score, kinds, exclude_adjacent=False):
                rows.append({"speed_kmh": speed, "n_runs": n_runs,
                                 "method": method.removesuffix("_score"), **row})
    table = pd.DataFrame(rows)
    table.to_csv(out / f"{name}-detection.csv", index=False)
    wide = table.pivot_table(index=["kind", "speed_kmh", "n_runs"], columns="method",
                             values=["n_defects", "auc", "top_k_recall",
                                     "kind_top_k_recall"]).round(3)
    (out / f"{name}.md").write_text(wide.to_string() + "\n")
    print(f"{name}: the defect lines pooled\n" + wide.to_string())


def _mask_adjacent(kinds: np.ndarray) -> np.ndarray:
    """Kinds with the sound sleepers beside a defect marked "adjacent" (not negatives)."""
    kinds = kinds.astype(object).copy()
    defect = kinds != ""
    near = np.zeros(kinds.size, bool)
    near[1:] |= defect[:-1]
    near[:-1] |= defect[1:]
    kinds[near & ~defect] = "adjacent"
    return kinds.astype(str)


if __name__ == "__main__":
    main()
