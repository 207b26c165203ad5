"""Hertz contact (Eq. 5): the implicit solve, static compression, loss and recovery of contact."""

from __future__ import annotations

from decimal import Decimal, localcontext

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from railldv.config import load_config
from railldv.dynamics import simulate_track
from railldv.dynamics.kernels import solve_contact
from railldv.oracles.dynamics import _contact_force

G_VTRACK = 4.57 * 0.065**-0.149 * 1e-8


#: The contact solves' inputs: free compression d [m], compliance s [m/N], Hertz G.
CONTACT_INPUTS = {"compression": st.floats(1e-10, 1e-3), "compliance": st.floats(1e-15, 1e-7),
                  "g": st.floats(1e-8, 1e-7)}


@settings(max_examples=300, deadline=None)
@given(**CONTACT_INPUTS)
def test_implicit_contact_solve_is_exact(compression, compliance, g):
    force, iterations = solve_contact(compression, compliance, g)
    assert iterations > 0
    delta = compression - compliance * force
    assert force > 0 and delta > 0
    # The residual of F = (delta/G)^(3/2) amplifies a relative error e of F to
    # e (1 + 1.5 s F / delta): most compression taken up by the compliance makes the
    # check ill-conditioned, not the solve (hypothesis found s F / delta = 21).
    condition = 1.0 + 1.5 * compliance * force / delta
    assert force == pytest.approx((delta / g) ** 1.5, rel=1e-13 * condition)
    assert force == pytest.approx(_contact_force(compression, compliance, g), rel=1e-12)


def _newton_deltas(d: Decimal, c: Decimal, n: int) -> list[Decimal]:
    """delta_0 = d, ..., delta_n of Newton on phi = delta + c delta^(3/2) - d, 60 digits."""
    deltas = [d]
    for _ in range(n):
        delta = deltas[-1]
        root = delta.sqrt()
        deltas.append(delta - (delta + c * delta * root - d) / (1 + Decimal("1.5") * c * root))
    return deltas


@settings(max_examples=200, deadline=None)
@given(**CONTACT_INPUTS)
def test_contact_newton_error_bound_and_the_force_to_round_off(compression, compliance, g):
    """solve_contact stops on e_{k+1} < 2.25 K step^2, K = c / (2 a phi'(delta_k)): checked
    on Newton in 60-digit arithmetic against its converged root, and the float force
    against that root."""
    with localcontext() as ctx:
        ctx.prec = 60
        d = Decimal(compression)
        c = Decimal(compliance) / (Decimal(g) * Decimal(g).sqrt())
        deltas = _newton_deltas(d, c, 20)
        exact = deltas[-1]
        for k in range(6):
            e_k, e_next = deltas[k] - exact, deltas[k + 1] - exact
            slack = Decimal("1e-55") * d  # the 60-digit arithmetic's own round-off
            assert -slack <= e_next <= e_k + slack  # monotone from above
            root = deltas[k].sqrt()
            bound = c / (2 * root * (1 + Decimal("1.5") * c * root))
            step = deltas[k] - deltas[k + 1]
            assert e_next <= bound * e_k * e_k + slack
            assert e_next <= Decimal("2.25") * bound * step * step + slack
        force_exact = float(exact * exact.sqrt() / (Decimal(g) * Decimal(g).sqrt()))
    force, _ = solve_contact(compression, compliance, g)
    condition = 1.0 + 1.5 * compliance * force_exact / float(exact)
    assert force == pytest.approx(force_exact, rel=5e-15 * condition)


def test_no_contact_force_without_compression():
    for compression in (0.0, -1e-6, -1.0):
        assert solve_contact(compression, 1e-10, G_VTRACK) == (0.0, 0)
        assert _contact_force(compression, 1e-10, G_VTRACK) == 0.0


def _compression(run):
    return run.wheel_displacement - run.rail_displacement_contact - run.irregularity


def test_start_is_static_with_hertz_compression_g_w_two_thirds():
    cfg = load_config("vtrack", {"simulation.x_start_m": 0.8, "simulation.x_end_m": 0.9,
                                 "vehicle.static_preload_n": 300.0})
    run = simulate_track(cfg, 10.0, seed=2, sleepers=[6])
    weight = cfg.vehicle.static_load_n
    assert weight == pytest.approx(90 * 9.81 + 300)
    assert run.contact_force[0] == weight
    assert _compression(run)[0] == pytest.approx(G_VTRACK * weight ** (2 / 3), rel=1e-12)
    # no drop transient: on a smooth rail the force stays at the static load
    # (a wheel released from an unloaded state would swing by ~100 % of W)
    smooth = cfg.with_overrides({"irregularity.enabled": False, "track.support_scatter": 0.0})
    start = simulate_track(smooth, 2.0, sleepers=[6]).contact_force[:200]
    assert np.max(np.abs(start / weight - 1)) < 1e-3  # measured 5e-5


@pytest.fixture(scope="module")
def rough_pass():
    """A rail rough enough (-85 dBW instead of -120 dBW) for the wheel to jump."""
    cfg = load_config("vtrack", {"irregularity.noise_power_dbw": -85.0, "simulation.x_end_m": 1.5})
    return simulate_track(cfg, 20.0, seed=1, sleepers=[0])


def test_contact_is_lost_and_recovered_on_a_rough_rail(rough_pass):
    force = rough_pass.contact_force
    assert np.all(force >= 0)
    airborne = force == 0
    assert airborne.any()
    starts = np.flatnonzero(np.diff(airborne.astype(int)) == 1)
    ends = np.flatnonzero(np.diff(airborne.astype(int)) == -1)
    assert starts.size >= 2 and ends.size >= 2  # several separate jumps, each landing
    assert not airborne[-1] or ends[-1] > starts[0]
    # off the rail the wheel is above it; on the rail Eq. 5 holds exactly
    compression = _compression(rough_pass)
    assert np.all(compression[airborne] <= 0)
    touching = ~airborne
    np.testing.assert_allclose(force[touching],
                               (compression[touching] / G_VTRACK) ** 1.5, rtol=1e-9)
    # impacts after landing exceed the static load
    assert force.max() > 2 * load_config("vtrack").vehicle.static_load_n
