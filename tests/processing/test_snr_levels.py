"""The speckle level of ``railldv.synthetic.field`` (``SynthSpec.noise_scale``), the knob of
the SNR-against-true-SNR evidence in docs/processing.md (``tools/eval_weighting.py
--noise-scales``).

Scaling the noise by k must leave the vibration alone and move every true SNR by exactly
-20 log10 k, and the recorded LDV signal must differ by (k - 1) times the noise, spikes
included; otherwise the table's true SNR column is not the SNR of its recordings.
"""

from __future__ import annotations

import numpy as np
import pytest

from railldv.config import load_config
from railldv.errors import InvalidParameterError
from railldv.parallel import Execution
from railldv.synthetic.field import SynthSpec, synthetic_recording
from railldv.synthetic.parts import segment_rms
from railldv.units import KMH_PER_MS

SCALE = 0.25


@pytest.fixture(scope="module")
def pair():
    cfg = load_config("ballasted")
    spec = SynthSpec(n_sleepers=10, speed_min_kmh=12.0, speed_max_kmh=24.0,
                     n_simulated_speeds=2, seed=5, body_vibration=False, truth_series=True)
    one = Execution(workers=1)
    base = synthetic_recording(cfg, spec, execution=one)
    scaled = synthetic_recording(cfg, SynthSpec(**{**spec.__dict__, "noise_scale": SCALE,
                                                    "truth_series": False}), execution=one)
    return base, scaled


@pytest.mark.slow
def test_noise_scale_moves_the_true_snr_by_exactly_its_decibels(pair):
    base, scaled = pair
    shift_db = -20 * np.log10(SCALE)
    for key in ("snr_db", "snr_db_surface", "snr_db_surface_band", "snr_db_weighted"):
        np.testing.assert_allclose(scaled.truth[key], np.asarray(base.truth[key]) + shift_db,
                                   atol=1e-9, err_msg=key)
    for key in ("rms_vibration", "rms_vibration_surface", "rms_vibration_surface_band"):
        np.testing.assert_array_equal(scaled.truth[key], base.truth[key])
    np.testing.assert_allclose(scaled.truth["rms_noise_surface"],
                               SCALE * np.asarray(base.truth["rms_noise_surface"]), rtol=1e-12)
    assert scaled.truth_attrs["noise_scale"] == SCALE


@pytest.mark.slow
def test_noise_scale_scales_the_recorded_noise_spikes_included(pair):
    base, scaled = pair
    x1 = np.asarray(base.ldv_velocity.data, float)
    xk = np.asarray(scaled.ldv_velocity.data, float)
    # x = v + n and x_k = v + k n: (x - x_k) / (1 - k) is the noise the base recording
    # carries; its RMS over each centre segment must be the truth's (spikes included, else
    # it falls short where the spikes are) and it must dominate the vibration (field SNR)
    noise = (x1 - xk) / (1 - SCALE)
    centre_t = np.asarray(base.truth["ldv_sleeper_times_s"])
    centre_v = np.asarray(base.truth["speed_kmh"]) / KMH_PER_MS
    rms = segment_rms(noise, centre_t, centre_v, base.track.sleeper_width_m,
                      base.ldv_velocity.fs_hz)
    np.testing.assert_allclose(rms, base.truth["rms_noise"], rtol=1e-4)
    assert np.all(rms > 3 * np.asarray(base.truth["rms_vibration"]))


@pytest.mark.slow
def test_truth_series_are_the_recorded_signal_and_its_truth(pair):
    base, _ = pair
    vib, noise = (np.asarray(base.truth[k], float) for k in ("vibration_m_s", "noise_m_s"))
    x = np.asarray(base.ldv_velocity.data, float)
    np.testing.assert_allclose(vib + noise, x, atol=1e-6 * np.abs(x).max())
    centre_t = np.asarray(base.truth["ldv_sleeper_times_s"])
    centre_v = np.asarray(base.truth["speed_kmh"]) / KMH_PER_MS
    d, fs = base.track.sleeper_width_m, base.ldv_velocity.fs_hz
    np.testing.assert_allclose(segment_rms(noise, centre_t, centre_v, d, fs),
                               base.truth["rms_noise"], rtol=1e-4)
    np.testing.assert_allclose(segment_rms(vib, centre_t, centre_v, d, fs),
                               base.truth["rms_vibration"], rtol=1e-4)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_noise_scale_must_be_positive_and_finite(bad):
    with pytest.raises(InvalidParameterError, match="noise_scale"):
        SynthSpec(noise_scale=bad).check()


def test_cli_rejects_a_noise_scale_of_zero_in_one_line(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    out = tmp_path / "x.h5"
    src = str(Path(__file__).resolve().parents[2] / "src")  # this checkout's railldv
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    bad = subprocess.run([sys.executable, "-m", "railldv", "synth-recording", "--out", str(out),
                          "--noise-scale", "0"], capture_output=True, text=True, timeout=300,
                         env=env)
    assert bad.returncode == 2, bad.stderr
    assert "noise_scale must be finite and > 0" in bad.stderr
    assert "Traceback" not in bad.stderr and not out.exists()
