"""The train-track model of Section 2.1 and Appendix A as matrices (z positive downward, SI).

Track degrees of freedom, in this order: the rail's Ritz modal coordinates
``q_1..q_nm`` (Eq. A.2; mass-normalised, so their mass matrix is the identity)
followed by the sleeper displacements ``z_s1..z_sns`` (Eq. 3). The quarter
vehicle (Eqs. 1-2) is a separate two-DOF system ``(z_v, z_w)``; the two parts
interact only through the Hertz contact force (Eq. 5).

Sleeper ``i`` (0-based) sits at ``x_si = (i + 1/2) d_s``, the paper's
``(i - 1/2) d_s`` with 1-based ``i``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from railldv.config import GRAVITY_M_S2, RailLdvConfig, RailParams, TrackParams, VehicleParams
from railldv.dynamics.convergence import auto_n_modes, resolve_n_modes
from railldv.dynamics.timoshenko import contact_residual_flexibility, timoshenko_modal
from railldv.errors import InvalidParameterError, SimulationError
from railldv.rng import generator

#: Scattered support parameters are clipped at this fraction of their nominal value,
#: so that a rare far-tail draw cannot make a pad stiffness zero or negative.
SUPPORT_FLOOR_FRACTION = 0.01

SUPPORT_FIELDS = (
    "rail_pad_stiffness_n_per_m",
    "rail_pad_damping_n_s_per_m",
    "sleeper_pad_stiffness_n_per_m",
    "sleeper_pad_damping_n_s_per_m",
)


@dataclass(frozen=True)
class Supports:
    """Per-sleeper support parameters k_ri, c_ri, k_si, c_si (Eq. 3), arrays of length n_s.

    ``support_gap_m`` (None: every support bilateral) holds, per sleeper, the void under a
    hanging sleeper: NaN where the ballast support is the linear spring-damper of Eq. 3,
    g >= 0 where it is unilateral, pushing up with k_s (z_s - g) + c_s dz_s/dt only while
    z_s > g (z positive downward).
    """

    rail_pad_stiffness_n_per_m: np.ndarray
    rail_pad_damping_n_s_per_m: np.ndarray
    sleeper_pad_stiffness_n_per_m: np.ndarray
    sleeper_pad_damping_n_s_per_m: np.ndarray
    support_gap_m: np.ndarray | None = None

    @classmethod
    def nominal(cls, track: TrackParams) -> Supports:
        """Every sleeper with the nominal values of ``track`` (and its defects)."""
        n = track.n_sleepers
        return apply_defects(
            cls(*(np.full(n, float(getattr(track, name))) for name in SUPPORT_FIELDS)), track)

    def as_dict(self) -> dict[str, np.ndarray]:
        out = {name: getattr(self, name) for name in SUPPORT_FIELDS}
        if self.support_gap_m is not None:
            out["support_gap_m"] = self.support_gap_m
        return out

    @property
    def unilateral(self) -> np.ndarray:
        """Boolean mask of the sleepers with a unilateral (voided) ballast support."""
        if self.support_gap_m is None:
            return np.zeros(self.rail_pad_stiffness_n_per_m.size, bool)
        return np.isfinite(self.support_gap_m)

    def open_supports(self) -> Supports:
        """These supports with the unilateral ones removed (k_s = c_s = 0 there)."""
        open_ = self.unilateral
        k_s = np.where(open_, 0.0, self.sleeper_pad_stiffness_n_per_m)
        c_s = np.where(open_, 0.0, self.sleeper_pad_damping_n_s_per_m)
        return Supports(self.rail_pad_stiffness_n_per_m, self.rail_pad_damping_n_s_per_m,
                        k_s, c_s, None)


def apply_defects(supports: Supports, track: TrackParams) -> Supports:
    """``supports`` with the ``track.defects`` applied (factors on pads or ballast, voids)."""
    if not track.defects:
        return supports
    k_r, c_r, k_s, c_s = (np.array(getattr(supports, n), float) for n in SUPPORT_FIELDS)
    gap = np.full(k_r.size, np.nan) if supports.support_gap_m is None else np.array(
        supports.support_gap_m, float)
    for defect in track.defects:
        i = defect.sleeper
        k_factor, c_factor = defect.factors
        if defect.kind == "void":
            gap[i] = defect.gap_m
        elif defect.on_pad:
            k_r[i] *= k_factor
            c_r[i] *= c_factor
        else:
            k_s[i] *= k_factor
            c_s[i] *= c_factor
    return Supports(k_r, c_r, k_s, c_s, gap if np.isfinite(gap).any() else None)


def draw_supports(track: TrackParams, seed: int) -> Supports:
    """Per-sleeper supports ~ Gaussian(nominal, support_scatter x nominal) (Section 5.1).

    The draws come from ``generator(seed, "support")`` in a fixed order (a
    4 x n_s standard-normal array, rows k_r, c_r, k_s, c_s), so a seed gives the
    same track for any speed. Values are clipped at
    ``SUPPORT_FLOOR_FRACTION`` x nominal. ``support_scatter = 0`` gives the
    nominal values exactly.
    """
    n = track.n_sleepers
    nominal = Supports(*(np.full(n, float(getattr(track, name))) for name in SUPPORT_FIELDS))
    if track.support_scatter == 0:
        return apply_defects(nominal, track)
    draws = generator(seed, "support").standard_normal((4, track.n_sleepers))
    values = []
    for row, name in enumerate(SUPPORT_FIELDS):
        base = getattr(nominal, name)
        scattered = base * (1.0 + track.support_scatter * draws[row])
        values.append(np.maximum(scattered, SUPPORT_FLOOR_FRACTION * base))
    # defects after the scatter: a defective sleeper keeps its own draw (same seed, same
    # track) with the defect on top
    return apply_defects(Supports(*values), track)


def absorbing_profile(track: TrackParams) -> np.ndarray:
    """Extra damping multiple of each sleeper: F ((N_a - j) / N_a)^2 for the j-th from an end.

    j = 0 is the outermost sleeper; sleepers beyond N_a from both ends get 0 (Section
    "Ends" of docs/models.md: a graded absorbing layer under the rail).
    """
    n, n_a = track.n_sleepers, track.absorbing_end_sleepers
    profile = np.zeros(n)
    if n_a:
        ramp = track.absorbing_damping_factor * (np.arange(n_a, 0, -1) / n_a) ** 2
        profile[:n_a] = ramp
        profile[n - n_a:] = ramp[::-1]
    return profile


def with_absorbing_ends(supports: Supports, track: TrackParams) -> Supports:
    """``supports`` with the absorbing end sleepers' pad damping raised: c (1 + profile)."""
    if track.absorbing_end_sleepers == 0:
        return supports
    gain = 1.0 + absorbing_profile(track)
    # replace, not a new Supports: a voided sleeper keeps its gap
    return replace(
        supports,
        rail_pad_damping_n_s_per_m=supports.rail_pad_damping_n_s_per_m * gain,
        sleeper_pad_damping_n_s_per_m=supports.sleeper_pad_damping_n_s_per_m * gain,
    )


def sleeper_positions(track: TrackParams) -> np.ndarray:
    """Sleeper centres x_si = (i + 1/2) d_s for 0-based i [m]."""
    return (np.arange(track.n_sleepers) + 0.5) * track.sleeper_spacing_m


def mode_shapes(x_m: np.ndarray, n_modes: int, length_m: float, mass_per_length: float):
    """Z_h(x) = sqrt(2/(m_r l)) sin(h pi x / l), h = 1..n_m (Eq. A.1), shape (len(x), n_m)."""
    x = np.asarray(x_m, dtype=float).reshape(-1, 1)
    h = np.arange(1, n_modes + 1)
    return np.sqrt(2.0 / (mass_per_length * length_m)) * np.sin(h * np.pi * x / length_m)


def rail_modal_frequencies_rad_s(rail: RailParams, length_m: float,
                                 n_modes: int | None = None) -> np.ndarray:
    """Free (unsupported) rail mode frequencies (h pi / l)^2 sqrt(EI / m_r) [rad/s].

    ``n_modes`` (needed when ``rail.n_modes = "auto"``) overrides ``rail.n_modes``.
    """
    if n_modes is None and rail.n_modes == "auto":
        raise InvalidParameterError(
            'rail.n_modes = "auto" depends on the track; pass n_modes '
            "(railldv.dynamics.convergence.resolve_n_modes(config))")
    h = np.arange(1, (rail.n_modes if n_modes is None else int(n_modes)) + 1)
    return (h * np.pi / length_m) ** 2 * np.sqrt(
        rail.bending_stiffness_n_m2 / rail.mass_per_length_kg_per_m
    )


@dataclass(frozen=True)
class TrackModel:
    """Mass, damping and stiffness of the track part (Eq. 3 and Eq. A.3)."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    n_modes: int
    length_m: float
    mass_per_length: float
    sleeper_positions_m: np.ndarray
    #: stiffness of each rail coordinate: EI/m_r (h pi / l)^4 (Euler-Bernoulli) [1/s^2]
    modal_stiffness: np.ndarray
    sleeper_mass_kg: float
    supports: Supports
    #: mass of each rail coordinate q_h (1: Euler-Bernoulli; Timoshenko: rotary inertia) [-]
    modal_mass: np.ndarray | None = None
    #: static flexibility of the truncated modes under the wheel, in series with the
    #: contact (Timoshenko only: its shear part converges as 1/n_m; 0 for the paper's rail)
    contact_residual_m_per_n: float = 0.0

    @property
    def n_dof(self) -> int:
        return self.mass.shape[0]

    @property
    def sleeper_shapes(self) -> np.ndarray:
        """Z(x_si), shape (n_s, n_m): the rail's modal displacement at each sleeper."""
        return self.shapes(self.sleeper_positions_m)

    @property
    def mode_scale(self) -> float:
        """sqrt(2 / (m_r l)), the amplitude of every mode shape."""
        return float(np.sqrt(2.0 / (self.mass_per_length * self.length_m)))

    def shapes(self, x_m: np.ndarray) -> np.ndarray:
        """Mode shapes Z(x), shape (len(x), n_m)."""
        return mode_shapes(x_m, self.n_modes, self.length_m, self.mass_per_length)

    def load_vector(self, x_m: float) -> np.ndarray:
        """Generalised force of a unit downward point load on the rail at ``x_m``."""
        f = np.zeros(self.n_dof)
        f[: self.n_modes] = self.shapes(np.array([x_m]))[0]
        return f

    def static_deflection(self, load_n: float, x_m: float) -> np.ndarray:
        """Static track state under a point load ``load_n`` at ``x_m``.

        K^-1 f for a linear track. With voided sleepers, the active set: each unilateral
        support adds k_s to its sleeper's diagonal and k_s g to the load while closed;
        start all open, close those with z_s > g, open those pushing down, repeat until
        no support changes (the exact solution of the piecewise-linear problem).
        """
        force = self.load_vector(x_m) * load_n
        uni = np.flatnonzero(self.supports.unilateral)
        if uni.size == 0:
            return np.linalg.solve(self.stiffness, force)
        k_s = self.supports.sleeper_pad_stiffness_n_per_m[uni]
        gap = self.supports.support_gap_m[uni]
        rows = self.n_modes + uni
        closed = np.zeros(uni.size, bool)
        for _ in range(4 * uni.size + 4):
            k = self.stiffness.copy()
            f = force.copy()
            k[rows[closed], rows[closed]] += k_s[closed]
            f[rows[closed]] += k_s[closed] * gap[closed]
            u = np.linalg.solve(k, f)
            now = u[rows] > gap
            if np.array_equal(now, closed):
                return u
            closed = now
        raise SimulationError("the static contact of the voided sleepers did not settle")


def assemble_track(
    rail: RailParams,
    track: TrackParams,
    supports: Supports,
    *,
    n_modes: int | None = None,
) -> TrackModel:
    """Assemble M, C, K of the rail modes plus sleepers (Eq. A.3 and Eq. 3).

    ``n_modes`` overrides ``rail.n_modes`` (for convergence studies; :func:`build_models`
    passes the count resolved with the separation band). ``rail.n_modes = "auto"``
    without it resolves on the pinned-pinned frequency alone. Support arrays may be
    zero (an unsupported rail) for checks of the rail modes.
    """
    if n_modes is not None:
        nm = int(n_modes)
    elif rail.n_modes == "auto":
        nm = auto_n_modes(rail, track)
    else:
        nm = int(rail.n_modes)
    ns = track.n_sleepers
    length = track.rail_length_m
    xs = sleeper_positions(track)
    zs = mode_shapes(xs, nm, length, rail.mass_per_length_kg_per_m)  # (ns, nm)
    residual = 0.0
    if rail.beam_theory == "timoshenko":
        modal_mass, omega2 = timoshenko_modal(rail, length, nm)
        residual = contact_residual_flexibility(rail, length, nm)
    else:
        modal_mass = np.ones(nm)
        omega2 = (np.arange(1, nm + 1) * np.pi / length) ** 4 * (
            rail.bending_stiffness_n_m2 / rail.mass_per_length_kg_per_m
        )

    def coupled(pad: np.ndarray, below: np.ndarray, modal_diag: np.ndarray) -> np.ndarray:
        out = np.zeros((nm + ns, nm + ns))
        out[:nm, :nm] = np.diag(modal_diag) + zs.T @ (pad[:, None] * zs)
        out[:nm, nm:] = -zs.T * pad[None, :]
        out[nm:, :nm] = out[:nm, nm:].T
        out[nm:, nm:] = np.diag(pad + below)
        return out

    linear = supports.open_supports()
    stiffness = coupled(
        linear.rail_pad_stiffness_n_per_m, linear.sleeper_pad_stiffness_n_per_m, omega2
    )
    damping = coupled(
        linear.rail_pad_damping_n_s_per_m, linear.sleeper_pad_damping_n_s_per_m,
        np.zeros(nm),
    )
    mass = np.diag(np.concatenate([modal_mass, np.full(ns, track.sleeper_mass_kg)]))
    return TrackModel(mass, damping, stiffness, nm, length, rail.mass_per_length_kg_per_m, xs,
                      omega2, track.sleeper_mass_kg, supports, modal_mass, residual)


@dataclass(frozen=True)
class VehicleModel:
    """Quarter vehicle (Eqs. 1-2), DOFs (z_v, z_w), with gravity and the static preload."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    gravity_force: np.ndarray
    static_load_n: float
    hertz_coefficient: float


def assemble_vehicle(vehicle: VehicleParams) -> VehicleModel:
    """M, C, K and the constant (gravity + preload) force of the quarter vehicle."""
    k, c = vehicle.suspension_stiffness_n_per_m, vehicle.suspension_damping_n_s_per_m
    coupling = np.array([[1.0, -1.0], [-1.0, 1.0]])
    gravity = np.array(
        [
            vehicle.mass_kg * GRAVITY_M_S2 + vehicle.static_preload_n,
            vehicle.wheel_mass_kg * GRAVITY_M_S2,
        ]
    )
    return VehicleModel(
        mass=np.diag([vehicle.mass_kg, vehicle.wheel_mass_kg]),
        damping=c * coupling,
        stiffness=k * coupling,
        gravity_force=gravity,
        static_load_n=vehicle.static_load_n,
        hertz_coefficient=vehicle.hertz_coefficient,
    )


def hertz_force(compression_m: float, hertz_coefficient: float) -> float:
    """F_c = (delta / G)^(3/2) for delta > 0, else 0 (Eq. 5) [N]."""
    return (compression_m / hertz_coefficient) ** 1.5 if compression_m > 0 else 0.0


@dataclass(frozen=True)
class StaticState:
    """Static equilibrium under the vehicle weight with the wheel at x0."""

    track_displacement: np.ndarray
    vehicle_displacement: np.ndarray  # (z_v, z_w)
    contact_force_n: float
    hertz_compression_m: float


def static_equilibrium(
    track_model: TrackModel, vehicle_model: VehicleModel, x0_m: float, irregularity_m: float
) -> StaticState:
    """Exact static state: track under W at x0, Hertz compression G W^(2/3), suspension.

    W = (m_v + m_w) g + preload is carried by the contact; the suspension carries
    m_v g + preload. The track is linear, so its static problem is one solve.
    """
    load = vehicle_model.static_load_n
    u_track = track_model.static_deflection(load, x0_m)
    shape_at_contact = track_model.shapes(np.array([x0_m]))[0]
    rail_at_contact = float(shape_at_contact @ u_track[: track_model.n_modes]
                            + track_model.contact_residual_m_per_n * load)
    compression = vehicle_model.hertz_coefficient * load ** (2.0 / 3.0)
    z_w = rail_at_contact + irregularity_m + compression
    suspension = vehicle_model.gravity_force[0] / vehicle_model.stiffness[0, 0]
    return StaticState(u_track, np.array([z_w + suspension, z_w]), load, compression)


def build_models(config: RailLdvConfig, seed: int) -> tuple[TrackModel, VehicleModel, Supports]:
    """Track (with this seed's support scatter) and vehicle models for ``config``."""
    supports = with_absorbing_ends(draw_supports(config.track, seed), config.track)
    return (
        assemble_track(config.rail, config.track, supports, n_modes=resolve_n_modes(config)),
        assemble_vehicle(config.vehicle),
        supports,
    )
