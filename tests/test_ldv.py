"""The simulated LDV signal of a sleeper keeps its two parts and keys the noise per sleeper."""

from __future__ import annotations

import numpy as np
import pytest

import railldv
from railldv.config import load_config
from railldv.ldv import simulate_ldv_signal, sleeper_ldv_signal


@pytest.fixture(scope="module")
def run():
    return railldv.simulate_track(load_config("vtrack"), 20.0, seed=3, sleepers=[11, 12])


def test_signal_is_fragment_plus_noise(run):
    sig = sleeper_ldv_signal(run, 12)
    frag = run.fragment(12)
    assert np.array_equal(sig.vibration, frag.velocity)
    assert sig.noise.shape == sig.vibration.shape
    assert np.array_equal(sig.signal, sig.vibration + sig.noise)
    # 20 km/h over a 0.04 m sleeper at 100 kHz: 720 samples (Section 3.2's short segment).
    assert abs(sig.vibration.size - 720) <= 1
    assert sig.fs_hz == pytest.approx(1e5) and sig.speed_kmh == 20.0
    assert np.std(sig.noise) > 0


def test_noise_is_keyed_by_seed_and_sleeper(run):
    a = sleeper_ldv_signal(run, 12)
    assert np.array_equal(a.noise, sleeper_ldv_signal(run, 12).noise)
    other_sleeper = sleeper_ldv_signal(run, 11).noise
    n = min(other_sleeper.size, a.noise.size)
    assert abs(np.corrcoef(a.noise[:n], other_sleeper[:n])[0, 1]) < 0.2
    assert not np.array_equal(a.noise, sleeper_ldv_signal(run, 12, seed=4).noise)


def test_one_call_convenience_matches_the_two_steps(run):
    direct = simulate_ldv_signal("vtrack", 20.0, 12, seed=3)
    two_step = sleeper_ldv_signal(run, 12)
    assert np.array_equal(direct.vibration, two_step.vibration)
    assert np.array_equal(direct.noise, two_step.noise)
