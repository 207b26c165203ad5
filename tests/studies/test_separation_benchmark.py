"""The separation benchmark: seed roles, SNR scaling, and the default on held-out cases.

The full method-by-speed tables (three noise sources, 2-20 km/h, -5/+5 dB, held-out seeds)
come from tools/separation_benchmark.py (docs/separation.md); here a few held-out cases
check the claims that hold there, so that a regression of the default method fails CI.
"""

from __future__ import annotations

import numpy as np
import pytest

from railldv.config import RailLdvConfig
from railldv.metrics import snr_db
from railldv.separation import METHODS
from railldv.studies import separation_benchmark as sb


def test_seed_roles_never_share_a_seed():
    tuning = {sb.case_seed("tuning", i) for i in range(200)}
    held = {sb.case_seed("held-out", i) for i in range(200)}
    assert len(tuning) == 200 and len(held) == 200 and not tuning & held
    assert sb.case_seed("held-out", 3) == sb.case_seed("held-out", 3)
    with pytest.raises(ValueError):
        sb.case_seed("test", 0)


def test_noise_is_scaled_to_the_snr_of_eq13():
    rng = np.random.default_rng(0)
    vib = rng.standard_normal(1000)
    noise = rng.standard_t(2, 1000)
    noise[::7] = np.nan
    for target in (-5.0, 5.0):
        scaled = sb.scaled_to_snr(vib, noise, target)
        finite = np.isfinite(scaled)
        # Eq. 13 on the samples measured (RMS of each part separately)
        assert snr_db(vib, scaled[finite]) == pytest.approx(target, abs=1e-9)
        assert np.array_equal(finite, np.isfinite(noise))


def _scores(cases):
    out = {}
    grid = sb.baseline_grid()
    for case in cases:
        key = (case.source, case.sleeper)
        rows = {}
        for name, fn in {**grid, "paper": METHODS["paper"],
                         "default": METHODS["default"]}.items():
            sep = fn(case.signal, case.fs_hz)
            rows[name] = sb.score(case, name, np.asarray(sep.vibration), np.asarray(sep.noise))
        out[key] = rows
    return out, set(grid)


@pytest.fixture(scope="module")
def held_out_2kmh():
    cases = sb.make_cases(RailLdvConfig(), role="held-out", n_seeds=1, sleepers=(11, 13),
                          sources=("scatterers", "spike-trains"), speeds_kmh=(2.0,),
                          snrs_db=(-5.0,))
    return _scores(cases)


def test_default_beats_the_paper_at_2kmh_on_noise_it_was_not_written_for(held_out_2kmh):
    """Held-out seed 0, -5 dB: measured +0.051/+0.051 (scatterers), +0.005/+0.016 (spikes;
    +0.027/+0.045 before the median of three, which gives some of it back here)."""
    scores, _ = held_out_2kmh
    for (source, sleeper), rows in scores.items():
        gain = rows["default"].vibration_corr - rows["paper"].vibration_corr
        assert gain >= (0.03 if source == "scatterers" else 0.0), (source, sleeper, gain)
        assert rows["default"].noise_corr >= rows["paper"].noise_corr - 0.01


def test_default_beats_every_simple_method_on_spike_trains(held_out_2kmh):
    scores, grid = held_out_2kmh
    for (source, _), rows in scores.items():
        if source == "spike-trains":
            best = max(rows[m].vibration_corr for m in grid)
            assert rows["default"].vibration_corr >= best
