"""Detection evidence of ``railldv assess`` (issue 17): simulated lines with injected defects.

Runs the campaign study (:func:`railldv.condition.campaign.run_campaign`) on the
``ballasted`` preset: a line of 240 sleepers with 5 defects of each kind, recorded twice at
10, 20 and 30 km/h, and a line of the same length without defects (false flags). The line
seeds here (100 and 200) were not used while developing the method (that used seed 1).
Simulations, recordings and processed results are cached in --work (default
/tmp/railldv-condition-evidence); the tables go to --out as CSV and Markdown.

    PYTHONPATH=src python tools/condition_evidence.py [--work DIR] [--out DIR] [--quick]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from railldv.condition.campaign import run_campaign
from railldv.condition.settings import CampaignSettings
from railldv.config import load_config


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
            "sound": CampaignSettings(n_sleepers=240, speeds_kmh=(20.0,), defects_per_kind=1,
                                      kinds=("void",), line_seed=200),
        }
    args.out.mkdir(parents=True, exist_ok=True)
    for name, settings in lines.items():
        t0 = time.process_time()
        result = run_campaign(config, settings, args.work,
                              progress=lambda text, n=name: print(f"[{n}] {text}", flush=True))
        print(f"[{name}] CPU {time.process_time() - t0:.0f} s")
        det, ff = result.detection, result.false_flags
        det.to_csv(args.out / f"{name}-detection.csv", index=False)
        ff.to_csv(args.out / f"{name}-false-flags.csv", index=False)
        wide = det.pivot_table(index=["kind", "speed_kmh", "n_runs"], columns="method",
                               values=["auc", "top_k_recall"]).round(3)
        text = wide.to_string() + "\n\n" + ff.to_string(index=False) + "\n"
        (args.out / f"{name}.md").write_text(text)
        print(text)


if __name__ == "__main__":
    main()
