"""Print the evidence tables of docs/condition.md from the CSV files of
``tools/condition_evidence.py``, so the guide is rewritten from the results, not by hand.

    python tools/condition_evidence_docs.py tools/condition_evidence_results

Prints seven blocks, each headed by a comment naming the block of docs/condition.md it
replaces: line 100 (every kind), lines 300, 500 and 700 (voids, missing pads, all), the
two pooled tables and the false flags.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

KINDS = ("void", "missing_pad", "soft_pad", "stiff_pad", "degraded_ballast", "all")
COLUMNS = ("AUC", "levels", "naive", "top-k recall", "levels", "naive")
METHODS = {"condition[default]": "default", "condition[levels]": "levels",
           "naive_rms": "naive"}


def _table(header: tuple[str, ...], rows: list[str]) -> str:
    return "\n".join([f"| {' | '.join(header)} |", "| --- " * len(header) + "|", *rows])


def line_tables(results: Path, name: str, kinds: tuple[str, ...]) -> str:
    """Per kind, AUC and top-k recall by speed and runs: default, levels alone, naive."""
    frame = pd.read_csv(results / f"{name}-detection.csv")
    blocks = []
    for kind in kinds:
        part = frame[frame.kind == kind]
        rows = []
        for (speed, runs), group in part.groupby(["speed_kmh", "n_runs"]):
            auc = dict(zip(group.method.map(METHODS), group.auc, strict=True))
            top = dict(zip(group.method.map(METHODS), group.top_k_recall, strict=True))
            rows.append(f"| {speed:g} | {runs} | " + " | ".join(
                [f"{auc[m]:.3f}" for m in ("default", "levels", "naive")]
                + [f"{top[m]:.2f}" for m in ("default", "levels", "naive")]) + " |")
        blocks.append(f"**{kind}** ({int(part.n_defects.iloc[0])} defects)\n\n"
                      + _table(("speed [km/h]", "runs", *COLUMNS), rows))
    return "\n\n".join(blocks)


def pooled_table(results: Path, name: str) -> str:
    """The pooled lines: the default and naive from ``name``, the levels from its twin."""
    default = pd.read_csv(results / f"{name}-detection.csv")
    levels = pd.read_csv(results / f"{name}-levels-detection.csv")

    def pick(frame: pd.DataFrame, kind: str, runs: int, method: str) -> pd.Series:
        return frame[(frame.kind == kind) & (frame.n_runs == runs)
                     & (frame.method == method)].iloc[0]

    rows = []
    for kind in KINDS:
        for runs in (1, 2):
            d, n = pick(default, kind, runs, "anomaly"), pick(default, kind, runs, "naive_rms")
            lv = pick(levels, kind, runs, "anomaly")
            rows.append(f"| {kind} | {runs} | {int(d.n_defects)} | {d.auc:.3f} | {lv.auc:.3f} | "
                        f"{n.auc:.3f} | {d.top_k_recall:.2f} | {lv.top_k_recall:.2f} | "
                        f"{n.top_k_recall:.2f} |")
    return _table(("kind", "runs", "defects", *COLUMNS), rows)


def false_flags_table(results: Path) -> str:
    rows = []
    for name in ("defects", "defects-b", "defects-c", "defects-d", "sound"):
        frame = pd.read_csv(results / f"{name}-false-flags.csv")
        frame = frame.assign(order=frame.scoring.map({"default": 0, "levels": 1}))
        for _, x in frame.sort_values(["order", "speed_kmh", "n_runs"]).iterrows():
            rows.append(f"| {name} | {x.scoring} | {x.speed_kmh:g} | {x.n_runs} | {x.n_sound} "
                        f"| {x.false_flags} | {x.false_flag_rate:.4f} | "
                        f"{x.flagged_defects} of {x.n_defects} |")
    return _table(("line", "scoring", "speed [km/h]", "runs", "sound sleepers", "false flags",
                   "rate", "defects flagged"), rows)


def main() -> None:
    results = Path(sys.argv[1] if len(sys.argv) > 1 else "tools/condition_evidence_results")
    three = ("void", "missing_pad", "all")
    blocks = {
        "line 100": line_tables(results, "defects", KINDS),
        "line 300": line_tables(results, "defects-b", three),
        "line 500": line_tables(results, "defects-c", three),
        "line 700": line_tables(results, "defects-d", three),
        "pooled over lines 100 and 300": pooled_table(results, "pooled-100-300"),
        "pooled over lines 100, 300, 500 and 700": pooled_table(results, "pooled"),
        "false flags": false_flags_table(results),
    }
    for title, text in blocks.items():
        print(f"<!-- {title} -->\n{text}\n")


if __name__ == "__main__":
    main()
