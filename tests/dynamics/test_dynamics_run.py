"""TrackRun: what the LDV sees (Eq. 6), windows, speed scaling, its HDF5 file and bad input."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

import railldv
from railldv.config import load_config
from railldv.dynamics import METHODS, TrackRun, simulate_track
from railldv.dynamics.model import SUPPORT_FIELDS
from railldv.errors import ConfigError, InvalidParameterError, RecordingError
from railldv.synthetic.trackrun import (
    SERIES,
    SLEEPER_SERIES,
    read_track_run,
    write_track_run,
)


@pytest.fixture(scope="module")
def run():
    cfg = load_config("vtrack", {"simulation.x_end_m": 2.0})
    return simulate_track(cfg, 15.0, seed=3)


def test_time_base_and_positions(run):
    dt = run.config.simulation.time_step_s
    n = run.t.size
    np.testing.assert_allclose(run.t, np.arange(n) * dt, rtol=0, atol=0)
    np.testing.assert_allclose(np.diff(run.x_contact), 15.0 / 3.6 * dt, rtol=1e-9)
    assert run.x_contact[-1] <= 2.0 < run.x_contact[-1] + 15.0 / 3.6 * dt
    assert run.sleeper_displacement.shape == (n, 25)
    assert run.rail_displacement.shape == run.sleeper_velocity.shape == (n, 25)


def test_ldv_sees_the_sleeper_under_the_spot(run):
    d, offset = run.config.track.sleeper_width_m, run.config.ldv.laser_wheel_offset_m
    spot = run.x_contact + offset
    on = run.ldv_sleeper >= 0
    idx = run.ldv_sleeper[on]
    # Eq. 6: x_si - d/2 < x_c + dx < x_si + d/2, and nowhere else
    assert np.all(np.abs(spot[on] - run.sleeper_positions[idx]) < d / 2)
    gaps = np.min(np.abs(spot[~on, None] - run.sleeper_positions[None, :]), axis=1)
    assert np.all(gaps >= d / 2 - 1e-12)
    assert np.isnan(run.ldv_velocity[~on]).all()
    np.testing.assert_array_equal(run.ldv_velocity[on], run.sleeper_velocity[on, idx])
    # the spot crosses the sleepers in order, each for d / v
    frag = run.fragment(8)
    assert frag.t.size == pytest.approx(d / (15.0 / 3.6) / run.time_step_s, abs=1.5)
    np.testing.assert_array_equal(frag.velocity, run.sleeper_velocity[run.ldv_sleeper == 8, 8])
    assert run.fragment(24).t.size == 0  # the run ends before the spot reaches it


def test_response_window_is_plus_minus_one_and_a_half_spacings(run):
    window = run.response_window(5)
    xs, ds = run.sleeper_positions[5], run.config.track.sleeper_spacing_m
    inside = np.abs(run.x_contact - xs) <= 1.5 * ds
    np.testing.assert_array_equal(window.t, run.t[inside])
    np.testing.assert_array_equal(window.velocity, run.sleeper_velocity[inside, 5])
    assert run.response_window(5, half_width=0.1).t.size < window.t.size
    with pytest.raises(InvalidParameterError, match="half_width"):
        run.response_window(5, -1.0)


def test_recording_fewer_sleepers_changes_nothing_else(run):
    few = simulate_track(run.config, 15.0, seed=3, sleepers=[12, 4])
    np.testing.assert_array_equal(few.recorded_sleepers, [12, 4])
    np.testing.assert_array_equal(few.sleeper_velocity, run.sleeper_velocity[:, [12, 4]])
    np.testing.assert_array_equal(few.sleeper_displacement, run.sleeper_displacement[:, [12, 4]])
    np.testing.assert_array_equal(few.rail_displacement, run.rail_displacement[:, [12, 4]])
    np.testing.assert_array_equal(few.contact_force, run.contact_force)
    np.testing.assert_array_equal(few.ldv_velocity, run.ldv_velocity)
    assert few.column(4) == 1
    with pytest.raises(InvalidParameterError, match="not recorded"):
        few.response_window(7)
    for bad, says in ((1.0, "must be an integer index, got 1.0"), (True, "integer index"),
                      (25, r"outside 0\.\.24"), (-1, "outside")):
        with pytest.raises(InvalidParameterError, match=says):
            few.fragment(bad)


def test_support_parameters_are_recorded(run):
    k_r = run.supports.rail_pad_stiffness_n_per_m
    assert k_r.shape == (25,)
    assert 0.02 < k_r.std() / 200e6 < 0.09  # 5 % scatter in Table A1's vtrack preset
    same = simulate_track(run.config, 30.0, seed=3, sleepers=[0])
    np.testing.assert_array_equal(same.supports.sleeper_pad_damping_n_s_per_m,
                                  run.supports.sleeper_pad_damping_n_s_per_m)


def test_sleeper_velocity_grows_in_proportion_to_speed_on_a_smooth_rail(smooth_nominal):
    """Quasi-static regime: z_s depends on x_c only, so dz_s/dt = v dz_s/dx."""
    rms = []
    for speed in (2.5, 5.0, 10.0, 20.0, 40.0):
        r = simulate_track(smooth_nominal, speed, sleepers=[12])
        rms.append(np.sqrt(np.mean(r.response_window(12).velocity ** 2)))
    rms = np.array(rms)
    assert np.all(np.diff(rms) > 0)
    np.testing.assert_allclose(rms[1:] / rms[:-1], 2.0, rtol=0.03)


def test_hdf5_round_trip_is_exact(run, tmp_path):
    path = write_track_run(run, tmp_path / "pass.h5")
    back = read_track_run(path)
    assert back.config == run.config
    assert (back.seed, back.speed_kmh) == (run.seed, run.speed_kmh)
    for name in ("t", "x_contact", "contact_force", "wheel_displacement", "vehicle_displacement",
                 "irregularity", "rail_displacement_contact", "rail_displacement",
                 "sleeper_displacement", "sleeper_velocity", "recorded_sleepers",
                 "sleeper_positions", "ldv_velocity", "ldv_sleeper"):
        np.testing.assert_array_equal(getattr(back, name), getattr(run, name), err_msg=name)
        assert getattr(back, name).dtype == getattr(run, name).dtype, name
    for name, values in run.supports.as_dict().items():
        np.testing.assert_array_equal(getattr(back.supports, name), values)
    with h5py.File(path) as f:
        assert "rail_pad_stiffness_n_per_m = 200000000.0" in f.attrs["config_toml"]
        assert f.attrs["railldv_version"]
    np.testing.assert_array_equal(back.fragment(3).velocity, run.fragment(3).velocity)


def _write_as_railldv_0_1(run, path):
    """TrackRun.to_hdf5 of railldv 0.1, verbatim but for the atomic rename."""
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "railldv.TrackRun"
        f.attrs["format_version"] = 1
        f.attrs["railldv_version"] = railldv.__version__
        f.attrs["config_toml"] = run.config.to_toml()
        f.attrs["seed"] = int(run.seed)
        f.attrs["speed_kmh"] = float(run.speed_kmh)
        for name in (*SERIES, *SLEEPER_SERIES, "recorded_sleepers", "sleeper_positions"):
            f.create_dataset(name, data=getattr(run, name))
        group = f.create_group("supports")
        for name in SUPPORT_FIELDS:
            group.create_dataset(name, data=getattr(run.supports, name))


def test_hdf5_file_layout_is_the_one_of_earlier_releases(run, tmp_path):
    """The same bytes as railldv 0.1 wrote, every time; names and attributes as documented."""
    path = write_track_run(run, tmp_path / "a.h5")
    assert write_track_run(run, tmp_path / "b.h5").read_bytes() == path.read_bytes()
    _write_as_railldv_0_1(run, tmp_path / "old.h5")
    assert (tmp_path / "old.h5").read_bytes() == path.read_bytes()
    with h5py.File(path) as f:
        assert list(f.attrs) == ["config_toml", "format", "format_version", "railldv_version",
                                 "seed", "speed_kmh"]
        assert (f.attrs["format"], f.attrs["format_version"]) == ("railldv.TrackRun", 1)
        assert (f.attrs["seed"], f.attrs["speed_kmh"]) == (3, 15.0)
        assert list(f) == sorted([
            "t", "x_contact", "contact_force", "wheel_displacement", "vehicle_displacement",
            "irregularity", "rail_displacement_contact", "ldv_velocity", "ldv_sleeper",
            "rail_displacement", "sleeper_displacement", "sleeper_velocity",
            "recorded_sleepers", "sleeper_positions", "supports"])
        assert list(f["supports"]) == sorted(run.supports.as_dict())
        assert not any(f[name].attrs for name in f if name != "supports")


def test_the_old_methods_warn_and_write_the_same_file(run, tmp_path):
    with pytest.warns(DeprecationWarning, match=r"TrackRun\.to_hdf5\(path\) is deprecated .*"
                      r"railldv\.write_track_run\(run, path\)"):
        old = run.to_hdf5(tmp_path / "old.h5")
    assert old.read_bytes() == write_track_run(run, tmp_path / "new.h5").read_bytes()
    with pytest.warns(DeprecationWarning, match=r"railldv\.read_track_run\(path\)"):
        back = TrackRun.from_hdf5(old)
    np.testing.assert_array_equal(back.sleeper_velocity, run.sleeper_velocity)


def test_reading_something_else_names_the_file_and_field(run, tmp_path):
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    with pytest.raises(RecordingError, match=r"junk\.h5: not a readable HDF5 file"):
        read_track_run(junk)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = np.arange(3)
    with pytest.raises(RecordingError, match=r"other\.h5: not a railldv TrackRun file "
                       r"\(attribute 'format'"):
        read_track_run(other)
    broken = write_track_run(run, tmp_path / "broken.h5")
    with h5py.File(broken, "a") as f:
        del f["sleeper_velocity"]
    with pytest.raises(RecordingError, match=r"broken\.h5: no dataset 'sleeper_velocity'"):
        read_track_run(broken)
    with h5py.File(broken, "a") as f:
        f["sleeper_velocity"] = np.zeros((3, 25))
    with pytest.raises(RecordingError, match="'sleeper_velocity' has shape"):
        read_track_run(broken)
    with h5py.File(broken, "a") as f:
        del f["sleeper_velocity"]
        f["sleeper_velocity"] = run.sleeper_velocity
        f["supports/rail_pad_stiffness_n_per_m"][0] = 1.0  # readable again, but:
        f.attrs["config_toml"] = "preset = [broken"
    with pytest.raises(RecordingError, match="attribute 'config_toml' is not a valid config"):
        read_track_run(broken)
    with h5py.File(broken, "a") as f:
        del f.attrs["seed"]
    with pytest.raises(RecordingError, match=r"broken\.h5: missing attribute 'seed'"):
        read_track_run(broken)
    with pytest.raises(RecordingError, match=r"missing\.h5: no such file"):
        read_track_run(tmp_path / "missing.h5")


@pytest.mark.parametrize("speed", [0, -3.0, float("nan"), float("inf"), "fast", None])
def test_invalid_speeds_are_refused(speed):
    with pytest.raises(InvalidParameterError, match="speed_kmh"):
        simulate_track("vtrack", speed)


def test_invalid_arguments_and_config_values_are_refused():
    with pytest.raises(ConfigError, match=r"track\.support_scatter"):
        simulate_track(load_config("vtrack", {"track.support_scatter": 2.0}), 10.0)
    with pytest.raises(ConfigError, match=r"simulation\.time_step_s"):
        load_config("vtrack", {"simulation.time_step_s": -1e-5})
    with pytest.raises(ConfigError, match="no such preset or file"):
        simulate_track("no-such-track", 10.0)
    with pytest.raises(InvalidParameterError, match="seed"):
        simulate_track("vtrack", 10.0, seed=-1)
    with pytest.raises(InvalidParameterError, match="sleepers"):
        simulate_track("vtrack", 10.0, sleepers=[25])
    with pytest.raises(InvalidParameterError, match="sleepers"):
        simulate_track("vtrack", 10.0, sleepers=[1, 1])
    with pytest.raises(InvalidParameterError, match="method"):
        simulate_track("vtrack", 10.0, method="euler")
    assert "structured" in METHODS
    short = load_config("vtrack", {"simulation.x_start_m": 1.0, "simulation.x_end_m": 1.0000001})
    with pytest.raises(InvalidParameterError, match="shorter than one time step"):
        simulate_track(short, 50.0)
    with pytest.raises(InvalidParameterError, match="GiB"):
        simulate_track("vtrack", 0.01)


def test_progress_is_reported_up_to_the_last_step():
    calls = []
    cfg = load_config("vtrack", {"simulation.x_end_m": 0.2})
    run = simulate_track(cfg, 10.0, sleepers=[1], progress=lambda done, total: calls.append(
        (done, total)))
    done = [c[0] for c in calls]
    assert done == sorted(done) and len(calls) > 1
    assert calls[-1] == (run.t.size - 1, run.t.size - 1)
