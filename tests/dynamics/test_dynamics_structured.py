"""The production (structured) Newmark kernel against the dense numba baseline, step by step.

The baseline (:mod:`railldv.oracles.dynamics_numba`) integrates the whole system in dense
matrices, uses none of the structure the kernel exploits (the rail coordinates that
diagonalise T and Omega, the pads' products, the carried rail-at-sleeper projection),
and is checked itself against the NumPy reference.
"""

from __future__ import annotations

import numpy as np
import pytest

from railldv.config import load_config
from railldv.dynamics.model import build_models
from railldv.dynamics.simulate import integrate_pass, prepare_pass
from railldv.dynamics.solver import build_track_step, simultaneous_basis
from railldv.oracles.dynamics_numba import integrate_numba_baseline_pass

FIELDS = ("contact_force", "wheel_displacement", "vehicle_displacement",
          "rail_displacement_contact", "sleeper_displacement", "sleeper_velocity",
          "rail_displacement", "ldv_velocity")

#: (preset, speed km/h, run length m, voided sleeper, irregularity power dBW)
CASES = {"vtrack": (20.0, 0.45, 2, -110.0), "ballasted": (80.0, 2.4, 2, -90.0)}


def _voided_config(preset: str, beam: str):
    """The preset with one sleeper hanging over half its sound static deflection."""
    speed, x_end, sleeper, noise = CASES[preset]
    base = load_config(preset, {"simulation.x_end_m": x_end, "rail.beam_theory": beam,
                                "irregularity.noise_power_dbw": noise})
    track, vehicle, _ = build_models(base, 3)
    x_s = track.sleeper_positions_m[sleeper]
    sound = track.static_deflection(vehicle.static_load_n, x_s)[track.n_modes + sleeper]
    gap = 0.5 * sound
    cfg = base.with_overrides({"track.defects": [
        {"sleeper": sleeper, "kind": "void", "gap_m": float(gap)}]})
    return cfg, speed, sleeper, gap


@pytest.mark.parametrize("beam", ["euler-bernoulli", "timoshenko"])
@pytest.mark.parametrize("preset", ["vtrack", "ballasted"])
def test_structured_kernel_is_the_dense_newmark_with_a_voided_sleeper(preset, beam):
    cfg, speed, sleeper, gap = _voided_config(preset, beam)
    setup = prepare_pass(cfg, speed, seed=3)
    assert setup.supports.unilateral[sleeper]
    if beam == "timoshenko":
        assert not np.allclose(setup.track.modal_mass, 1.0)
        assert setup.track.contact_residual_m_per_n > 0
    base, fast = integrate_numba_baseline_pass(setup), integrate_pass(setup)
    for name in FIELDS:
        x, y = getattr(fast, name), getattr(base, name)
        assert np.array_equal(np.isnan(x), np.isnan(y)), name
        assert np.nanmax(np.abs(x - y)) / np.nanmax(np.abs(y)) < 1e-9, name  # measured <6e-13
    # the run exercised the unilateral support: the void both open and closed
    z = base.sleeper_displacement[:, sleeper]
    assert (z > gap).any() and (z < gap).any()
    assert 1 <= fast.max_contact_iterations


@pytest.mark.parametrize("preset", ["vtrack", "ballasted"])
def test_rail_coordinates_diagonalise_the_step_matrix_and_the_stiffness(preset):
    """V^T T V = I and V^T Omega V = diag(lam), and G = Zs V, for the preset's track."""
    cfg = load_config(preset, {"rail.beam_theory": "timoshenko"})
    track, _, _ = build_models(cfg, 0)
    step = build_track_step(track, 1e-5, 0.5, 0.25)
    nm, ns = track.n_modes, track.sleeper_positions_m.size
    v = step.basis
    rng = np.random.default_rng(0)
    t = np.diag(rng.uniform(1, 2, nm)) + 0.1 * np.ones((nm, nm))  # any SPD T
    omega2 = rng.uniform(0, 1e4, nm)
    w, lam = simultaneous_basis(t, omega2)
    np.testing.assert_allclose(w.T @ t @ w, np.eye(nm), atol=1e-12)
    np.testing.assert_allclose(w.T @ (omega2[:, None] * w), np.diag(lam), atol=1e-8 * lam.max())
    np.testing.assert_allclose(step.coupling[:ns, :nm], track.sleeper_shapes @ v, rtol=0,
                               atol=1e-14)
    np.testing.assert_allclose(step.basis_inverse @ v, np.eye(nm), atol=1e-10)
    assert not step.lam[nm:].any() and not step.coupling[ns:].any()  # padding stays zero


def _structured_args(setup, track=None):
    from railldv.dynamics.solver import build_vehicle_operator

    track = setup.track if track is None else track
    sim = setup.config.simulation
    dt, gamma, beta = sim.time_step_s, sim.newmark_gamma, sim.newmark_beta
    return (track, build_track_step(track, dt, gamma, beta),
            build_vehicle_operator(setup.vehicle, dt, gamma, beta))


def test_the_compiled_pass_stops_at_the_first_failed_block_and_says_where():
    """A non-finite state and a failed contact solve raise, at the end of the first block."""
    from dataclasses import replace

    from railldv.dynamics.solver import BLOCK_STEPS, integrate
    from railldv.errors import SimulationError

    setup = prepare_pass(load_config("vtrack", {"simulation.x_end_m": 0.2}), 20.0)
    x_stop = setup.x_contact[BLOCK_STEPS]
    rest = (setup.x_contact, setup.irregularity, setup.recorded, setup.ldv_sleeper)
    u = setup.static.track_displacement.copy()
    u[setup.track.n_modes + 3] = np.nan
    broken = replace(setup.static, track_displacement=u)
    with pytest.raises(SimulationError, match=f"non-finite near x = {x_stop:.6g} m"):
        integrate(*_structured_args(setup), broken, *rest)
    no_compliance = replace(setup.track, contact_residual_m_per_n=np.nan)
    with pytest.raises(SimulationError, match=f"did not converge near x = {x_stop:.6g} m"):
        integrate(*_structured_args(setup, no_compliance), setup.static, *rest)
    # with progress the pass is split into calls of several blocks: the same arithmetic
    whole = integrate(*_structured_args(setup), setup.static, *rest, block_steps=64)
    calls = []
    split = integrate(*_structured_args(setup), setup.static, *rest,
                      progress=lambda done, total: calls.append(done), block_steps=64)
    assert len(calls) > 1 and calls[-1] == setup.x_contact.size - 1
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(split, name), getattr(whole, name), err_msg=name)
