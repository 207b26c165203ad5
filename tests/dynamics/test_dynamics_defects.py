"""Support defects: configuration, statics of a voided sleeper, resonance shifts, the truth."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import linalg

from railldv.config import load_config
from railldv.dynamics import simulate_track
from railldv.dynamics.model import assemble_track, build_models, sleeper_positions
from railldv.errors import ConfigError, InvalidParameterError
from railldv.oracles.dynamics import flexibility_static_supports


def _cfg(*defects, **more):
    return load_config("vtrack", {"irregularity.enabled": False, "track.support_scatter": 0.0,
                                  "track.defects": list(defects), **more})


def void(sleeper=12, gap_m=1e-5):
    return {"sleeper": sleeper, "kind": "void", "gap_m": gap_m}


@pytest.mark.parametrize(("defect", "words"), [
    ({"sleeper": 3, "kind": "void"}, "needs gap_m"),
    ({"sleeper": 30, "kind": "soft_pad"}, "outside 0..24"),
    ({"sleeper": 3, "kind": "soft_pad", "gap_m": 1e-3}, "gap_m is for kind"),
    ({"sleeper": 3, "kind": "void", "gap_m": 1e-3, "stiffness_factor": 2}, "takes gap_m only"),
    ({"sleeper": 3, "kind": "rusty"}, "kind"),
    ({"sleeper": 3, "kind": "soft_pad", "stiffness_factor": -1}, "stiffness_factor"),
])
def test_bad_defects_are_refused_with_the_reason(defect, words):
    with pytest.raises(ConfigError, match=words):
        _cfg(defect)


def test_two_defects_on_one_sleeper_are_refused():
    with pytest.raises(ConfigError, match="two defects"):
        _cfg(void(3), {"sleeper": 3, "kind": "soft_pad"})


def test_defects_round_trip_through_toml(tmp_path):
    cfg = _cfg(void(12, 0.5e-3), {"sleeper": 4, "kind": "stiff_pad", "stiffness_factor": 3.0})
    path = tmp_path / "c.toml"
    path.write_text(cfg.to_toml())
    assert load_config(path) == cfg
    text = '[track]\n[[track.defects]]\nsleeper = 12\nkind = "void"\ngap_m = 0.5e-3\n'
    path.write_text(text)
    assert load_config(path).track.defects[0].gap_m == 0.5e-3
    assert "defects" not in load_config("vtrack").to_toml()  # sound tracks read as before


@pytest.mark.parametrize("gap_m", [0.0, 1e-5, 2e-5, 1e-4])
def test_static_voided_sleeper_is_the_flexibility_solution_with_the_gap(gap_m):
    """Ritz + active set against beam influence functions with R_i = k_eq (w_i - g)^+."""
    cfg = _cfg(void(12, gap_m))
    _, _, supports = build_models(cfg, 0)
    load = cfg.vehicle.static_load_n
    x12 = sleeper_positions(cfg.track)[12]
    fine = assemble_track(cfg.rail, cfg.track, supports, n_modes=100)
    u = fine.static_deflection(load, x12)[100:]
    forces, exact = flexibility_static_supports(cfg, supports, load, x12)
    np.testing.assert_allclose(u, exact, rtol=2e-3, atol=1e-4 * exact.max())
    assert forces.sum() == pytest.approx(load, rel=1e-3)  # equilibrium with the wheel
    if gap_m >= 1e-4:
        assert forces[12] == 0.0  # the gap stays open: the sleeper carries nothing


def test_a_void_shares_its_load_with_the_neighbours():
    load_of = {}
    for gap in (None, 1e-5, 1e-4):
        cfg = _cfg() if gap is None else _cfg(void(12, gap))
        _, _, supports = build_models(cfg, 0)
        x12 = sleeper_positions(cfg.track)[12]
        load_of[gap] = flexibility_static_supports(cfg, supports, 883.0, x12)[0]
    sound, partial, hanging = load_of[None], load_of[1e-5], load_of[1e-4]
    assert hanging[12] < partial[12] < sound[12]
    assert hanging[11] > partial[11] > sound[11]  # the neighbours take over
    assert hanging[13] == pytest.approx(hanging[11])


def test_slow_pass_over_a_void_closes_the_gap_as_the_static_solution_does():
    """The kernel's unilateral support against the exact static solution (quasi-static)."""
    gap = 1e-5
    cfg = _cfg(void(12, gap))
    run = simulate_track(cfg, 2.0, sleepers=[11, 12])
    _, _, supports = build_models(cfg, 0)
    x12 = run.sleeper_positions[12]
    static = flexibility_static_supports(cfg, supports, cfg.vehicle.static_load_n, x12)[1]
    z12 = run.sleeper_displacement[:, 1]
    assert z12.max() == pytest.approx(static[12], rel=0.03)
    assert z12.max() > gap  # contact closed under the wheel
    # the neighbour, largest with the wheel over it, carries more than on a sound track
    x11 = run.sleeper_positions[11]
    static11 = flexibility_static_supports(cfg, supports, cfg.vehicle.static_load_n, x11)[1]
    assert run.sleeper_displacement[:, 0].max() == pytest.approx(static11[11], rel=0.03)
    _, _, sound = build_models(_cfg(), 0)
    sound11 = flexibility_static_supports(_cfg(), sound, cfg.vehicle.static_load_n, x11)[1][11]
    assert run.sleeper_displacement[:, 0].max() > 1.03 * sound11
    assert z12.max() > 1.08 * sound11  # the hanging sleeper moves further (gap + less support)
    far = np.abs(run.x_contact - x12) > 6 * cfg.track.sleeper_spacing_m
    assert z12[far].max() < gap  # and open again away from it


def test_other_integrators_refuse_a_void():
    with pytest.raises(InvalidParameterError, match="voided"):
        simulate_track(_cfg(void(12)), 30.0, method="modal")


def _sleeper_mode_hz(cfg, sleeper=12):
    """Frequency of the undamped mode with most of its kinetic energy in ``sleeper``."""
    track, _, _ = build_models(cfg, 0)
    w2, modes = linalg.eigh(track.stiffness, track.mass)
    energy = modes**2 * np.diag(track.mass)[:, None]
    share = energy[track.n_modes + sleeper] / energy.sum(axis=0)
    return np.sqrt(w2[np.argmax(share)]) / (2 * np.pi)


@pytest.mark.parametrize(("kind", "direction"), [
    ("soft_pad", -1), ("missing_pad", -1), ("stiff_pad", +1), ("degraded_ballast", -1),
])
def test_resonance_of_the_defective_sleeper_moves_the_right_way(kind, direction):
    nominal = _sleeper_mode_hz(_cfg())
    defective = _sleeper_mode_hz(_cfg({"sleeper": 12, "kind": kind}))
    assert np.sign(defective - nominal) == direction
    assert abs(defective / nominal - 1) > 0.01


def test_pad_resonance_rises_with_pad_stiffness_towards_the_decoupled_closed_form():
    """Without a pad the sleeper is a mass on k_s (+ the residual k_r): sqrt(k / m_s) / 2 pi."""
    t = _cfg().track
    freqs = []
    for factor in (0.02, 0.25, 1.0, 4.0):
        cfg = _cfg({"sleeper": 12, "kind": "soft_pad", "stiffness_factor": factor})
        freqs.append(_sleeper_mode_hz(cfg))
    assert np.all(np.diff(freqs) > 0)
    decoupled = np.sqrt((0.02 * t.rail_pad_stiffness_n_per_m + t.sleeper_pad_stiffness_n_per_m)
                        / t.sleeper_mass_kg) / (2 * np.pi)
    assert freqs[0] == pytest.approx(decoupled, rel=0.05)


def test_the_run_lists_its_defects_and_applies_them_on_top_of_the_scatter():
    cfg = load_config("vtrack", {"track.defects": [void(5, 1e-3),
                                                   {"sleeper": 9, "kind": "missing_pad"}]})
    sound = load_config("vtrack")
    _, _, sup = build_models(cfg, 3)
    _, _, base = build_models(sound, 3)
    assert sup.rail_pad_stiffness_n_per_m[9] == pytest.approx(
        0.02 * base.rail_pad_stiffness_n_per_m[9])
    others = np.arange(25) != 9
    np.testing.assert_array_equal(sup.rail_pad_stiffness_n_per_m[others],
                                  base.rail_pad_stiffness_n_per_m[others])
    assert np.flatnonzero(sup.unilateral).tolist() == [5]
    run = simulate_track(load_config(cfg, {"simulation.x_end_m": 0.3}), 30.0, seed=3)
    assert [(d.sleeper, d.kind) for d in run.defects] == [(5, "void"), (9, "missing_pad")]
    assert run.supports.support_gap_m[5] == 1e-3
