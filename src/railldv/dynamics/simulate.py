"""``simulate_track``: one wheel pass over the track at constant speed."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from railldv.config import RailLdvConfig, load_config
from railldv.dynamics.blas import one_blas_thread
from railldv.dynamics.convergence import check_resolution, check_time_step
from railldv.dynamics.irregularity import IrregularityProfile, generate_profile
from railldv.dynamics.kernels import sleeper_under_spot
from railldv.dynamics.model import (
    StaticState,
    Supports,
    TrackModel,
    VehicleModel,
    build_models,
    static_equilibrium,
)
from railldv.dynamics.run import TrackRun
from railldv.dynamics.solver import (
    Integration,
    ProgressCallback,
    build_track_step,
    build_vehicle_operator,
    integrate,
)
from railldv.errors import InvalidParameterError
from railldv.rng import seed_sequence
from railldv.units import check_speed_kmh, kmh_to_ms

#: Integrators: "structured" (default, fastest), "modal" (diagonal recurrence) and
#: (The NumPy-per-step reference integrator is :mod:`railldv.oracles.dynamics`.)
METHODS = ("structured", "modal")

#: Refuse runs whose recorded arrays would exceed this many bytes.
MAX_OUTPUT_BYTES = 6 * 2**30


@dataclass(frozen=True)
class PassSetup:
    """Everything a pass needs before integration (shared by the fast and baseline paths)."""

    config: RailLdvConfig
    seed: int
    speed_kmh: float
    track: TrackModel
    vehicle: VehicleModel
    supports: Supports
    profile: IrregularityProfile
    static: StaticState
    x_contact: np.ndarray
    irregularity: np.ndarray
    recorded: np.ndarray
    ldv_sleeper: np.ndarray


def step_count(config: RailLdvConfig, speed_m_s: float) -> int:
    """N, the number of steps until the contact point reaches ``config.x_end_m``."""
    x0 = config.x_start_m
    dx = speed_m_s * config.simulation.time_step_s
    n_steps = math.floor((config.x_end_m - x0) / dx * (1.0 + 1e-12))
    if n_steps < 1:
        raise InvalidParameterError(
            f"the run from x = {x0} m to {config.x_end_m} m is shorter than one time step "
            f"at this speed ({dx:.3g} m); lengthen it or lower the speed"
        )
    return n_steps


def contact_positions(config: RailLdvConfig, speed_m_s: float) -> np.ndarray:
    """x_n = x_0 + n v dt for n = 0..N, the last step not beyond ``config.x_end_m``."""
    n_steps = step_count(config, speed_m_s)
    x = config.x_start_m + speed_m_s * config.simulation.time_step_s * np.arange(
        n_steps + 1
    )
    # clip round-off (the step count allows 1e-12 relative slack) so x_N <= x_end
    return np.minimum(x, config.x_end_m)


def _recorded(config: RailLdvConfig, sleepers: Sequence[int] | None) -> np.ndarray:
    n_s = config.track.n_sleepers
    if sleepers is None:
        return np.arange(n_s)
    try:
        rec = np.asarray(list(sleepers))
    except TypeError:
        raise InvalidParameterError(
            f"sleepers must be a list of indices, got {sleepers!r}"
        ) from None
    if rec.ndim != 1 or (rec.size and rec.dtype.kind not in "iu"):
        raise InvalidParameterError(f"sleepers must be a list of integer indices, got {sleepers!r}")
    if rec.size == 0 or rec.min() < 0 or rec.max() >= n_s or np.unique(rec).size != rec.size:
        raise InvalidParameterError(
            f"sleepers must be distinct indices in 0..{n_s - 1}, got {list(sleepers)}"
        )
    return rec.astype(np.int64)


def ldv_sleeper_index(config: RailLdvConfig, x_contact: np.ndarray) -> np.ndarray:
    """Sleeper under the LDV spot x_c + Delta x (Eq. 6: |spot - x_si| < d/2), else -1."""
    track = config.track
    out = np.empty(np.shape(x_contact), np.int64)
    sleeper_under_spot(np.asarray(x_contact, float), config.ldv.laser_wheel_offset_m,
                       track.sleeper_spacing_m, track.sleeper_width_m, track.n_sleepers, out)
    return out


def prepare_pass(
    config: RailLdvConfig | str | os.PathLike,
    speed_kmh: float,
    seed: int = 0,
    sleepers: Sequence[int] | None = None,
) -> PassSetup:
    """Validate the inputs and build models, profile, static state and outputs."""
    speed_kmh = check_speed_kmh(speed_kmh)
    seed_sequence(seed)  # validates the seed even when nothing random is drawn
    if not isinstance(config, RailLdvConfig):
        config = load_config(config)
    recorded = _recorded(config, sleepers)
    check_resolution(config)  # one ConvergenceWarning per process if n_modes is too few
    check_time_step(config, kmh_to_ms(speed_kmh))
    n_t = step_count(config, kmh_to_ms(speed_kmh)) + 1
    n_bytes = n_t * 8 * (10 + 3 * recorded.size)  # per-step series + per-sleeper arrays
    if n_bytes > MAX_OUTPUT_BYTES:
        raise InvalidParameterError(
            f"this run would record {n_bytes / 2**30:.1f} GiB ({n_t:,} steps); record fewer "
            "sleepers (sleepers=[...]), shorten simulation.x_end_m or raise the speed"
        )
    x_contact = contact_positions(config, kmh_to_ms(speed_kmh))
    track, vehicle, supports = build_models(config, int(seed))
    profile = generate_profile(config.irregularity, track.length_m, int(seed))
    irregularity = np.ascontiguousarray(profile.at(x_contact))
    static = static_equilibrium(track, vehicle, float(x_contact[0]), float(irregularity[0]))
    return PassSetup(config, int(seed), speed_kmh, track, vehicle, supports, profile, static,
                     x_contact, irregularity, recorded, ldv_sleeper_index(config, x_contact))


def run_from_integration(setup: PassSetup, result: Integration) -> TrackRun:
    """Wrap integrator output and its inputs as a TrackRun."""
    config = setup.config
    return TrackRun(
        config=config,
        seed=setup.seed,
        speed_kmh=setup.speed_kmh,
        t=np.arange(setup.x_contact.size) * config.simulation.time_step_s,
        x_contact=setup.x_contact,
        contact_force=result.contact_force,
        wheel_displacement=result.wheel_displacement,
        vehicle_displacement=result.vehicle_displacement,
        irregularity=setup.irregularity,
        rail_displacement_contact=result.rail_displacement_contact,
        rail_displacement=result.rail_displacement,
        sleeper_displacement=result.sleeper_displacement,
        sleeper_velocity=result.sleeper_velocity,
        recorded_sleepers=setup.recorded,
        sleeper_positions=setup.track.sleeper_positions_m,
        ldv_velocity=result.ldv_velocity,
        ldv_sleeper=setup.ldv_sleeper,
        supports=setup.supports,
    )


def integrate_pass(setup: PassSetup, method: str = "structured",
                   progress: ProgressCallback | None = None) -> Integration:
    """Run one of the integrators in :data:`METHODS` on a prepared pass.

    BLAS is held to one thread: the per-block products are small, and extra BLAS
    threads only contend for the cores (measured several times slower on a busy machine).
    """
    with one_blas_thread():
        return _integrate(setup, method, progress)


def _integrate(setup: PassSetup, method: str, progress: ProgressCallback | None) -> Integration:
    sim = setup.config.simulation
    dt, gamma, beta = sim.time_step_s, sim.newmark_gamma, sim.newmark_beta
    args = (setup.static, setup.x_contact, setup.irregularity, setup.recorded, setup.ldv_sleeper)
    if method == "structured":
        step = build_track_step(setup.track, dt, gamma, beta)
        vehicle_op = build_vehicle_operator(setup.vehicle, dt, gamma, beta)
        return integrate(setup.track, step, vehicle_op, *args, progress=progress)
    if setup.supports.unilateral.any():
        raise InvalidParameterError(
            f"method {method!r} cannot simulate voided sleepers (a unilateral support); "
            "use method='structured'")
    if method == "modal":
        from railldv.dynamics.modal import build_modal_operator, integrate_modal

        op = build_modal_operator(setup.track, dt, gamma, beta)
        vehicle_op = build_vehicle_operator(setup.vehicle, dt, gamma, beta)
        return integrate_modal(setup.track, op, vehicle_op, *args, progress=progress)
    raise InvalidParameterError(f"method must be one of {', '.join(METHODS)}, got {method!r}")


def simulate_track(
    config: RailLdvConfig | str | os.PathLike,
    speed_kmh: float,
    *,
    seed: int = 0,
    sleepers: Sequence[int] | None = None,
    progress: ProgressCallback | None = None,
    method: str = "structured",
) -> TrackRun:
    """Simulate one wheel pass over the track at ``speed_kmh`` (Section 2.1).

    Parameters
    ----------
    config
        A :class:`RailLdvConfig`, a preset name or a TOML file.
    speed_kmh
        Train speed v [km/h], finite and > 0.
    seed
        Keys the rail irregularity and the per-sleeper support scatter; one seed
        is one physical track at every speed.
    sleepers
        0-based sleepers whose displacement, velocity and rail displacement are
        recorded (default all). What the LDV sees is recorded for every sleeper.
    progress
        Called as ``progress(steps_done, steps_total)`` after each block of steps.
    method
        Integrator, one of :data:`METHODS`; all are the same Newmark scheme and
        agree to round-off. Keep the default unless cross-checking.

    Returns
    -------
    TrackRun
        From static equilibrium at x_0 until the contact point reaches
        ``config.x_end_m``, on the time base t = n dt.
    """
    if method not in METHODS:
        raise InvalidParameterError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    # one BLAS thread for the small dense set-up too (measured: a 52 x 52 solve took
    # milliseconds with the BLAS threads contending on a busy machine)
    with one_blas_thread():
        setup = prepare_pass(config, speed_kmh, seed, sleepers)
        return run_from_integration(setup, _integrate(setup, method, progress))
