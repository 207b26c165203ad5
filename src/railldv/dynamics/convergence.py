"""Rail modes needed to resolve the band of interest (``rail.n_modes = "auto"``).

The rail is expanded in the sine modes of a simply supported beam of length
l = n_s d_s; mode h has the free-rail frequency f_h = (h pi / l)^2 sqrt(EI / m_r) / (2 pi),
and mode h = n_s is at the pinned-pinned frequency f_pp. A truncated expansion
represents the track's response up to a frequency well below its last mode: the
static deflection converges as the tail sum of 1/h^4, a resonance at f as
(f / f_h)^2. ``"auto"`` keeps the modes up to :data:`AUTO_FREQUENCY_MARGIN` times
the highest frequency of interest, the higher of the separation's f_H and f_pp
(three times its bending wavenumber): on the presets 75 (vtrack) and 93 (ballasted)
modes, for which the static sleeper deflection is within 0.03 % of the exact discrete
solution, the receptance within 0.14 dB of an exact beam-element model of the same
rail up to 0.9 f_pp, and the pinned-pinned peak is resolved (docs/models.md,
convergence table; at 50 modes vtrack is still 1.2 dB off). An explicit count that
cannot resolve the separation band (modes up to the margin times f_H) is used as
given, with one :class:`ConvergenceWarning` per process.
"""

from __future__ import annotations

import math
import warnings

from railldv.config import RailLdvConfig, RailParams, TrackParams

#: Auto modes reach this multiple of the highest frequency of interest [-].
AUTO_FREQUENCY_MARGIN = 9.0

_WARNED: set[tuple] = set()


class ConvergenceWarning(UserWarning):
    """The rail's mode count cannot resolve the configured frequency band."""


def pinned_pinned_frequency_hz(rail: RailParams, track: TrackParams) -> float:
    """f_pp = (pi / d_s)^2 sqrt(EI / m_r) / (2 pi) of an Euler-Bernoulli rail [Hz].

    For ``rail.beam_theory = "timoshenko"`` the bending-branch frequency at the
    wavenumber pi / d_s (:mod:`railldv.dynamics.timoshenko`).
    """
    if rail.beam_theory == "timoshenko":
        from railldv.dynamics.timoshenko import timoshenko_pinned_pinned_hz

        return timoshenko_pinned_pinned_hz(rail, track.sleeper_spacing_m)
    wavenumber = math.pi / track.sleeper_spacing_m
    return wavenumber**2 * math.sqrt(
        rail.bending_stiffness_n_m2 / rail.mass_per_length_kg_per_m) / (2.0 * math.pi)


def modes_up_to(rail: RailParams, track: TrackParams, f_hz: float) -> int:
    """The fewest sine modes whose last free-rail frequency f_h is at least ``f_hz``."""
    omega = 2.0 * math.pi * f_hz
    wavenumber = (omega**2 * rail.mass_per_length_kg_per_m / rail.bending_stiffness_n_m2) ** 0.25
    return max(1, math.ceil(wavenumber * track.rail_length_m / math.pi * (1.0 - 1e-12)))


def auto_n_modes(rail: RailParams, track: TrackParams, f_high_hz: float = 0.0) -> int:
    """Modes up to AUTO_FREQUENCY_MARGIN x max(f_H, f_pp) (counted on the Euler-Bernoulli
    dispersion, which for a Timoshenko rail keeps a few modes more than needed)."""
    # the pinned-pinned wavenumber pi / d_s sets the count, whatever the beam theory
    f_pp = modes_frequency(rail, track.sleeper_spacing_m, 1)
    band = max(float(f_high_hz), f_pp)
    return modes_up_to(rail, track, AUTO_FREQUENCY_MARGIN * band)


def resolve_n_modes(config: RailLdvConfig) -> int:
    """The number of rail modes the model uses for ``config`` ("auto" resolved)."""
    if config.rail.n_modes == "auto":
        return auto_n_modes(config.rail, config.track, config.separation.f_high_hz)
    return int(config.rail.n_modes)


def band_modes_needed(config: RailLdvConfig) -> int:
    """Modes needed to resolve the separation band up to f_H (with the margin)."""
    return modes_up_to(config.rail, config.track,
                       AUTO_FREQUENCY_MARGIN * config.separation.f_high_hz)


def check_resolution(config: RailLdvConfig) -> int:
    """The resolved mode count; warns once per process if it cannot resolve the band."""
    n_modes = resolve_n_modes(config)
    needed = band_modes_needed(config)
    if n_modes < needed:
        key = (n_modes, needed, config.track.n_sleepers, config.separation.f_high_hz)
        if key not in _WARNED:
            _WARNED.add(key)
            f_top = modal_frequency_hz(config.rail, config.track, n_modes) / AUTO_FREQUENCY_MARGIN
            f_pp = pinned_pinned_frequency_hz(config.rail, config.track)
            warnings.warn(
                f"rail.n_modes = {n_modes} resolves the track only up to about {f_top:.0f} Hz, "
                f"below the separation band's f_H = {config.separation.f_high_hz:g} Hz "
                f"(pinned-pinned f_pp = {f_pp:.0f} Hz); set rail.n_modes = \"auto\" "
                f"({auto_n_modes(config.rail, config.track, config.separation.f_high_hz)} "
                "modes) for a converged model, or keep the paper's count to reproduce it",
                ConvergenceWarning, stacklevel=3)
    return n_modes


def modal_frequency_hz(rail: RailParams, track: TrackParams, h: int) -> float:
    """Euler-Bernoulli free-rail frequency of sine mode ``h`` [Hz] (the mode count's scale)."""
    return modes_frequency(rail, track.rail_length_m, h)


def modes_frequency(rail: RailParams, length_m: float, h: int) -> float:
    """(h pi / l)^2 sqrt(EI / m_r) / (2 pi) [Hz]."""
    return (h * math.pi / length_m) ** 2 * math.sqrt(
        rail.bending_stiffness_n_m2 / rail.mass_per_length_kg_per_m) / (2.0 * math.pi)


#: Fewest time steps per shortest irregularity wavelength lambda_stop before a run warns.
MIN_STEPS_PER_WAVELENGTH = 4.0


def check_time_step(config: RailLdvConfig, speed_m_s: float) -> None:
    """Warn once if the wheel crosses lambda_stop in fewer than MIN_STEPS_PER_WAVELENGTH steps.

    The irregularity excites the contact up to v / lambda_stop; with fewer than four steps
    per period the Newmark step (period error ~ (omega dt)^2 / 12) and the sampling of the
    profile no longer follow it (ballasted, dt = 10 us: up to 450 km/h; vtrack: 36 km/h).
    """
    irr = config.irregularity
    if not irr.enabled:
        return
    travel = speed_m_s * config.simulation.time_step_s
    steps = irr.stopband_wavelength_m / travel
    if steps < MIN_STEPS_PER_WAVELENGTH:
        key = ("dt", config.simulation.time_step_s, irr.stopband_wavelength_m, speed_m_s)
        if key not in _WARNED:
            _WARNED.add(key)
            fine = irr.stopband_wavelength_m / (MIN_STEPS_PER_WAVELENGTH * speed_m_s)
            warnings.warn(
                f"at {speed_m_s * 3.6:g} km/h the wheel crosses the shortest irregularity "
                f"wavelength ({irr.stopband_wavelength_m:g} m) in {steps:.1f} time steps; set "
                f"simulation.time_step_s <= {fine:.3g} s (and ldv.sampling_rate_hz to match) "
                "to resolve the excitation", ConvergenceWarning, stacklevel=3)
