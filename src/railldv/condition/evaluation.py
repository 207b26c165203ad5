"""Detection quality against a known truth: ROC AUC and top-k recall per defect kind."""

from __future__ import annotations

import numpy as np
from scipy.stats import rankdata

#: A position label that is neither a defect nor a negative (e.g. beside a defect).
IGNORED = "adjacent"


def roc_auc(score: np.ndarray, positive: np.ndarray) -> float:
    """Area under the ROC curve = P(score of a positive > score of a negative) (ties 1/2).

    The Mann-Whitney U statistic over the ranks; NaN scores rank lowest. NaN if either
    class is empty.
    """
    s = np.where(np.isfinite(score), score, -np.inf)
    pos = np.asarray(positive, bool)
    n_pos, n_neg = int(pos.sum()), int((~pos).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    ranks = rankdata(s)
    return float((ranks[pos].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def top_k_recall(score: np.ndarray, positive: np.ndarray, k: int) -> float:
    """Share of the positives among the ``k`` highest scores (ties broken by position)."""
    pos = np.asarray(positive, bool)
    if pos.sum() == 0:
        return float("nan")
    s = np.where(np.isfinite(score), score, -np.inf)
    top = np.argsort(-s, kind="stable")[:k]
    return float(pos[top].sum() / pos.sum())


def detection_table(score: np.ndarray, kinds: np.ndarray, *, exclude_adjacent: bool = True):
    """Per defect kind: n, AUC against the sound sleepers, top-k recall (k = all defects).

    ``kinds`` holds each position's defect kind ("" sound, :data:`IGNORED` neither
    positive nor negative). With ``exclude_adjacent`` the
    sound sleepers right beside a defect are not counted as negatives (a void's neighbours
    carry its load and do differ; an inspector sent there finds the void next to them).
    Returns a list of dicts (kind, n_defects, auc, top_k_recall: share of the kind's
    defects among the k highest scores of all positions, k = all defects;
    kind_top_k_recall: the same among the kind's defects and the sound sleepers only,
    k = the kind's defects, i.e. as if it were the only kind on the line).
    """
    kinds = np.asarray(kinds).astype(str)
    ignored = kinds == IGNORED
    defect = (kinds != "") & ~ignored
    near = ignored.copy()
    if exclude_adjacent:
        near[1:] |= defect[:-1]
        near[:-1] |= defect[1:]
    negative = ~defect & ~near
    k = int(defect.sum())
    rows = []
    for kind in sorted(set(kinds[defect])):
        mine = kinds == kind
        keep = mine | negative
        rows.append({"kind": kind, "n_defects": int(mine.sum()),
                     "auc": roc_auc(score[keep], mine[keep]),
                     "top_k_recall": top_k_recall(score, mine, k),
                     "kind_top_k_recall": top_k_recall(score[keep], mine[keep],
                                                       int(mine.sum()))})
    if k:
        keep = defect | negative
        rows.append({"kind": "all", "n_defects": k, "auc": roc_auc(score[keep], defect[keep]),
                     "top_k_recall": top_k_recall(score, defect, k),
                     "kind_top_k_recall": top_k_recall(score[keep], defect[keep], k)})
    return rows
