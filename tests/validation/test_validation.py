"""Validation and calibration against simulator-made lab recordings (issue 9).

Recordings: railldv.validation.simulated_lab_recording with vtrack-lab, support
scatter 0, laps at 8 and 12 km/h, one trackside accelerometer on the centre sleeper
with white sensor noise of 0.05 m/s^2 RMS (about 0.8 % of the sleeper-velocity RMS after
integration, concentrated below 70 Hz).
"""

from __future__ import annotations

import numpy as np
import pytest

import railldv
from railldv.errors import RecordingError
from railldv.validation import SimulatedLabSpec, simulated_lab_recording, validate_recording
from railldv.validation.calibrate import calibrate

NOISE_M_S2 = 0.05


@pytest.fixture(scope="module")
def config():
    return railldv.load_config("vtrack-lab", overrides={"track.support_scatter": 0.0})


@pytest.fixture(scope="module")
def lab_file(tmp_path_factory, config):
    """The "measurement" comes from a second model: the laps are integrated by the modal
    recurrence (``railldv.dynamics.modal``, diagonalised), while the validation simulates
    with the default structured Newmark integrator; the two agree only if both are right."""
    from railldv import dynamics

    structured = dynamics.simulate_track
    calls = []

    def modal(*args, **kwargs):
        calls.append(args[1] if len(args) > 1 else kwargs["speed_kmh"])
        kwargs["method"] = "modal"
        return structured(*args, **kwargs)

    path = tmp_path_factory.mktemp("val") / "lab.h5"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(dynamics, "simulate_track", modal)
        rec = simulated_lab_recording(config, SimulatedLabSpec(sensor_noise_m_s2=NOISE_M_S2))
    assert calls == [8.0, 12.0]  # every lap from the second model
    railldv.write_recording(path, rec)
    return path


@pytest.fixture(scope="module")
def matched(lab_file, config):
    return validate_recording(lab_file, config)


def test_matched_config_deviations_near_zero(matched):
    t = matched.table
    assert list(np.round(t.speed_kmh, 6)) == [8.0, 12.0]
    assert (t.n_passes == 1).all() and (t.n_noise_segments >= 20).all()
    # same model, same irregularity seed: only the sensor noise differs
    assert np.all(np.abs(t.rms_ratio - 1) < 0.01)
    assert np.all(t.spectral_log_deviation < 0.05)
    assert np.all(t.log_spectrum_correlation > 0.99)
    # noise: independent speckle realisations, so statistical differences only
    assert np.all(np.abs(t.noise_std_deviation) < 0.08)
    assert np.all(np.abs(t.noise_spectrum_deviation) < 0.08)


def test_softer_rail_pad_in_validation_config(lab_file, config, matched):
    soft = config.with_overrides({"track.rail_pad_stiffness_n_per_m":
                                  0.8 * config.track.rail_pad_stiffness_n_per_m})
    t = validate_recording(lab_file, soft).table
    # the softer pad gives the simulated sleeper 2-3 % more RMS velocity
    # (direct simulation) and more energy above 800 Hz: the measurement (nominal pad)
    # has RMS ratio < 1 and negative log ratios in the upper bands.
    assert np.all(t.rms_ratio < matched.table.rms_ratio - 0.015)
    bands = validate_recording(lab_file, soft).bands()
    upper = bands[bands.band_low_hz > 800]
    matched_upper = matched.bands()[matched.bands().band_low_hz > 800]
    assert np.all(upper.log_ratio.to_numpy() < matched_upper.log_ratio.to_numpy() - 0.02)


def test_calibration_recovers_parameters(tmp_path, config):
    t = config.track
    true = {"k_r": 1.25 * t.rail_pad_stiffness_n_per_m,
            "k_s": 0.8 * t.sleeper_pad_stiffness_n_per_m,
            "c_s": 1.3 * t.sleeper_pad_damping_n_s_per_m}
    gen = config.with_overrides({"track.rail_pad_stiffness_n_per_m": true["k_r"],
                                 "track.sleeper_pad_stiffness_n_per_m": true["k_s"],
                                 "track.sleeper_pad_damping_n_s_per_m": true["c_s"]})
    path = tmp_path / "cal.h5"
    railldv.write_recording(path, simulated_lab_recording(
        gen, SimulatedLabSpec(speckle=False, sensor_noise_m_s2=NOISE_M_S2)))
    # 80 Hz: the lowest third octave (50-63 Hz) is dominated by the integrated sensor noise
    res = calibrate(path, ("k_r", "k_s", "c_s"), config, options={"band_hz": (80.0, 1500.0)})
    errors = res.fitted / np.array([true[n] for n in res.names]) - 1
    assert np.all(np.abs(errors) < 0.05), errors
    assert res.identifiable.all()
    assert res.rms_residual < 0.1 * res.rms_residual_initial
    toml = res.config_toml("vtrack-lab")
    out = tmp_path / "fit.toml"
    out.write_text(toml)
    loaded = railldv.load_config(out)
    assert loaded.track.rail_pad_stiffness_n_per_m == pytest.approx(res.fitted[0], rel=1e-5)

    # Not identifiable: the rail-pad damping has no influence below 400 Hz.
    res2 = calibrate(path, ("k_s", "c_r"), config, options={"band_hz": (80.0, 400.0)},
                     max_evaluations=12)
    assert bool(res2.identifiable[0]) and not bool(res2.identifiable[1])
    assert res2.relative_uncertainty[1] > 0.25


def test_no_trackside_noise_still_runs(tmp_path, config):
    rec = simulated_lab_recording(config, SimulatedLabSpec(speeds_kmh=(12.0,)))
    rec.trackside = None
    path = tmp_path / "no_ts.h5"
    railldv.write_recording(path, rec)
    res = validate_recording(path, config)
    assert "no trackside accelerometers" in res.message
    assert len(res.table) == 1 and res.table.n_passes[0] == 0
    assert np.isnan(res.table.rms_ratio[0]) and np.isfinite(res.table.noise_std_deviation[0])
    with pytest.raises(RecordingError, match="cannot calibrate"):
        calibrate(path, ("k_s",), config)
