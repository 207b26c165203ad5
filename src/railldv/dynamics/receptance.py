"""Track receptance: the rail's displacement per unit harmonic force, from the model's matrices.

The track part of the model (rail modes q, sleepers z; :mod:`railldv.dynamics.model`)
under a harmonic point force F e^{i omega t} at x_0 responds with

    (K + i omega C - omega^2 M) u = b(x_0) F,     z_r(x) = b(x)^T u,

so the receptance is H(x, x_0; omega) = b(x)^T D(omega)^-1 b(x_0), D the dynamic
stiffness. The sleepers are coupled only to the rail (their block of D is
diagonal), so they are eliminated exactly per frequency (a Schur complement)
and one n_m x n_m complex solve per frequency remains. Per-sleeper support
arrays enter through the matrices, so a scattered or defective track works the
same way. Engineers compare H with hammer tests (point: x = x_0; transfer: x != x_0).

The pinned-pinned frequency (a bending wave of wavelength 2 d_s with nodes at the
sleepers) of an Euler-Bernoulli rail is f_pp = (pi / d_s)^2 sqrt(EI / m_r) / (2 pi).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railldv.config import RailLdvConfig
from railldv.dynamics.convergence import pinned_pinned_frequency_hz, resolve_n_modes
from railldv.dynamics.model import (
    Supports,
    TrackModel,
    assemble_track,
    draw_supports,
    with_absorbing_ends,
)
from railldv.dynamics.timoshenko import residual_flexibility
from railldv.errors import InvalidParameterError


@dataclass(frozen=True)
class TrackReceptance:
    """H(x, x_0; f) of the modelled track [m/N], rows frequencies, columns responses."""

    frequency_hz: np.ndarray  #: f, shape (n_f,)
    load_x_m: float  #: x_0, where the unit force acts on the rail [m]
    response_x_m: np.ndarray  #: x, rail positions of the response, shape (n_x,) [m]
    receptance_m_per_n: np.ndarray  #: complex H, shape (n_f, n_x) [m/N]
    n_modes: int  #: rail modes of the model used
    pinned_pinned_hz: float  #: f_pp of the rail (Euler-Bernoulli) [Hz]

    @property
    def magnitude_db(self) -> np.ndarray:
        """20 log10(|H| / (1 m/N)) [dB re 1 m/N]."""
        return 20.0 * np.log10(np.abs(self.receptance_m_per_n))

    @property
    def phase_rad(self) -> np.ndarray:
        """arg H [rad] (0: in phase with the downward force)."""
        return np.angle(self.receptance_m_per_n)


def dynamic_receptance(track: TrackModel, f_hz: np.ndarray, load_x_m: float,
                       response_x_m: np.ndarray) -> np.ndarray:
    """b(x)^T (K + i omega C - omega^2 M)^-1 b(x_0) of ``track``, shape (n_f, n_x) [m/N]."""
    nm = track.n_modes
    b0 = track.shapes(np.array([load_x_m]))[0]
    bx = track.shapes(np.asarray(response_x_m, dtype=float))
    kk, cc, mm = track.stiffness, track.damping, track.mass
    out = np.empty((f_hz.size, bx.shape[0]), dtype=complex)
    for i, f in enumerate(f_hz):
        omega = 2.0 * math.pi * f
        d = kk + 1j * omega * cc - omega**2 * mm
        d_rr, d_rs, d_ss = d[:nm, :nm], d[:nm, nm:], np.diag(d[nm:, nm:])
        # sleepers couple only to the rail: their block is diagonal (Schur complement, exact)
        reduced = d_rr - (d_rs / d_ss[None, :]) @ d_rs.T
        out[i] = bx @ np.linalg.solve(reduced, b0)
    return out


def _as_positions(x_m, length_m: float, name: str) -> np.ndarray:
    try:
        x = np.atleast_1d(np.asarray(x_m, dtype=float))
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be rail positions in m, got {x_m!r}") from None
    if x.ndim != 1 or x.size == 0 or not np.all(np.isfinite(x)):
        raise InvalidParameterError(f"{name} must be finite rail positions in m, got {x_m!r}")
    if np.any(x <= 0) or np.any(x >= length_m):
        raise InvalidParameterError(
            f"{name} must lie strictly inside the rail (0, {length_m:g}) m, got {x.tolist()}")
    return x


def _as_frequencies(f_hz) -> np.ndarray:
    try:
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    except (TypeError, ValueError):
        raise InvalidParameterError(f"f_hz must be frequencies in Hz, got {f_hz!r}") from None
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise InvalidParameterError(f"f_hz must be finite frequencies >= 0 Hz, got {f_hz!r}")
    return f


def track_receptance(
    config: RailLdvConfig,
    f_hz,
    x_m: float,
    *,
    response_x_m=None,
    seed: int | None = None,
) -> TrackReceptance:
    """Point (and transfer) receptance of the modelled track from its matrices.

    Parameters
    ----------
    config
        The track (``rail``, ``track``); ``rail.n_modes`` modes (``"auto"`` resolved),
        as in a simulation.
    f_hz
        Frequencies [Hz], >= 0.
    x_m
        Where the unit force acts on the rail [m] (e.g. a sleeper centre
        (i + 1/2) d_s, or mid-bay i d_s).
    response_x_m
        Rail positions of the response [m]; default ``x_m`` (the point receptance).
    seed
        None: the nominal supports; an integer: the scattered supports of that
        seed's track (the same draw as :func:`railldv.simulate_track`). Absorbing end
        sleepers (``track.absorbing_end_sleepers``) are applied either way.
    """
    length = config.track.rail_length_m
    x0 = float(_as_positions(x_m, length, "x_m")[0]) if np.ndim(x_m) == 0 else None
    if x0 is None:
        raise InvalidParameterError(f"x_m must be one rail position in m, got {x_m!r}")
    resp = np.array([x0]) if response_x_m is None else _as_positions(
        response_x_m, length, "response_x_m")
    freqs = _as_frequencies(f_hz)
    supports = with_absorbing_ends(Supports.nominal(config.track) if seed is None else
                                   draw_supports(config.track, int(seed)), config.track)
    n_modes = resolve_n_modes(config)
    track = assemble_track(config.rail, config.track, supports, n_modes=n_modes)
    from threadpoolctl import threadpool_limits

    # one BLAS thread: the solves are small, and more threads only contend (measured 50x
    # slower on the shared machine)
    with threadpool_limits(limits=1, user_api="blas"):
        values = dynamic_receptance(track, freqs, x0, resp)
    if config.rail.beam_theory == "timoshenko":
        # static correction for the truncated modes (their shear part converges as 1/n_m)
        values = values + residual_flexibility(config.rail, track.length_m, n_modes, resp,
                                               x0)[None, :]
    return TrackReceptance(
        frequency_hz=freqs,
        load_x_m=x0,
        response_x_m=resp,
        receptance_m_per_n=values,
        n_modes=n_modes,
        pinned_pinned_hz=pinned_pinned_frequency_hz(config.rail, config.track),
    )
