"""The simulated defect line: windows, their defects, the truth codes, bad input."""

from __future__ import annotations

import itertools

import pytest

from railldv.condition.campaign import place_defects
from railldv.condition.evaluation import detection_table, roc_auc, top_k_recall
from railldv.condition.settings import CampaignSettings
from railldv.config import DEFECT_KINDS, load_config
from railldv.errors import InvalidParameterError
from railldv.synthetic.defects import DefectLine


def test_each_defect_sits_in_its_window_at_the_same_place_on_the_line():
    line = DefectLine(n_sleepers=60, defects=((3, "void"), (14, "soft_pad"), (59, "stiff_pad")))
    cfg = load_config("ballasted")
    assert line.usable == 11 and line.n_windows == 6
    for sleeper, kind in ((3, "void"), (14, "soft_pad"), (59, "stiff_pad")):
        window = sleeper // line.usable
        wcfg = line.window_config(cfg, window)
        (defect,) = wcfg.track.defects
        assert defect.kind == kind
        assert defect.sleeper == line.margin + sleeper % line.usable
        assert wcfg.track.n_sleepers == line.window_sleepers
        assert wcfg.rail.n_modes == 2 * line.window_sleepers
    assert line.window_config(cfg, 0).track.defects[0].gap_m == line.void_gap_m
    assert not line.window_config(cfg, 2).track.defects
    codes = line.codes()
    assert codes[3] == 1 + DEFECT_KINDS.index("void") and codes.sum() == 1 + 2 + 4
    assert line.window_seed(0) != line.window_seed(1)


def test_bad_lines_are_refused():
    with pytest.raises(InvalidParameterError, match="distinct"):
        DefectLine(n_sleepers=40, defects=((3, "void"), (3, "soft_pad"))).check()
    with pytest.raises(InvalidParameterError, match="window_sleepers"):
        DefectLine(window_sleepers=8, margin=4).check()


def test_campaign_defects_are_spaced_and_every_kind_appears():
    settings = CampaignSettings(n_sleepers=240, defects_per_kind=5)
    defects = place_defects(settings)
    positions = [p for p, _ in defects]
    assert len(defects) == 25 and min(positions) >= 8 and max(positions) < 232
    assert min(b - a for a, b in itertools.pairwise(positions)) >= 6
    assert sorted({k for _, k in defects}) == sorted(settings.kinds)
    assert place_defects(settings) == defects  # deterministic per line seed
    with pytest.raises(InvalidParameterError, match="need about"):
        CampaignSettings(n_sleepers=60, defects_per_kind=5).check_kinds()


def test_auc_and_recall_against_an_independent_reference():
    sklearn_metrics = pytest.importorskip("sklearn.metrics")
    import numpy as np

    rng = np.random.default_rng(4)
    score = rng.standard_normal(300)
    positive = rng.random(300) < 0.1
    score[positive] += 1.0
    score[:5] = 0.25  # ties
    assert roc_auc(score, positive) == pytest.approx(
        sklearn_metrics.roc_auc_score(positive, score), abs=1e-12)
    assert top_k_recall(score, positive, 300) == 1.0
    best = np.argsort(-score)[:10]
    assert top_k_recall(score, positive, 10) == positive[best].sum() / positive.sum()
    kinds = np.where(positive, "void", "")
    rows = {r["kind"]: r for r in detection_table(score, kinds, exclude_adjacent=False)}
    assert rows["void"]["auc"] == pytest.approx(roc_auc(score, positive))
