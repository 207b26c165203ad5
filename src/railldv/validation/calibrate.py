"""``calibrate``: fit track parameters so the simulated sleeper responses match trackside ones.

Objective (all speeds at once): for every speed group g of trackside passes and every
log band b of ``band_hz`` (:mod:`railldv.validation.compare`),
``ln(B_sim,g,b(theta) / B_meas,g,b)``, plus ``rms_weight * ln(RMS_sim,g / RMS_meas,g)``;
the parameters are ``theta_j = ln(p_j / p_j0)`` (start: the config's values), bounded to
``|theta_j| <= ln(bound_factor)``, fitted by :func:`scipy.optimize.least_squares`
(trust-region reflective). During the fit ``track.support_scatter = 0`` and the seed is
fixed (``validation.seed``), so the objective is a deterministic, smooth function of theta.

The Jacobian is by forward differences of ``fd_step`` in theta; the base point and the
perturbed points of each Jacobian are evaluated as independent tasks
(:func:`railldv.parallel.run_tasks`, one task per point and speed).

Uncertainty: at the optimum, ``cov(theta) = s^2 (J^T J)^+`` with ``s^2 = |r|^2 / (m - n)``;
since theta is a log, ``sigma_theta`` is the relative standard uncertainty of p. A
parameter is reported **not identifiable** when its relative uncertainty exceeds
``max_relative_uncertainty`` (default 0.25), when its Jacobian column is below
``1e-6`` of the largest one (no influence on the bands used), or when its correlation
with another parameter exceeds 0.95 in magnitude (only a combination is determined).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from railldv.config import LAB_PRESET, RailLdvConfig, load_config
from railldv.errors import InvalidParameterError, RecordingError
from railldv.metrics import nan_rms, pooled_rms
from railldv.parallel import Execution, run_tasks
from railldv.validation import compare
from railldv.validation.measured import NO_TRACKSIDE_MESSAGE, read_measured, speed_key
from railldv.validation.options import ValidationOptions, resolve_validation_options
from railldv.validation.simulated import SpeedTask, default_simulated_sleeper, simulate_speed

#: Short names of the calibratable track parameters.
PARAMETERS = {
    "k_r": "track.rail_pad_stiffness_n_per_m",
    "k_s": "track.sleeper_pad_stiffness_n_per_m",
    "c_r": "track.rail_pad_damping_n_s_per_m",
    "c_s": "track.sleeper_pad_damping_n_s_per_m",
}


def parameter_key(name: str) -> str:
    """Config key of a short name (k_r, k_s, c_r, c_s) or of a dotted key itself."""
    if name in PARAMETERS:
        return PARAMETERS[name]
    if name.count(".") == 1:
        return name
    raise InvalidParameterError(f"unknown parameter {name!r}; use {', '.join(PARAMETERS)} or a "
                                "dotted config key such as track.sleeper_mass_kg")


def _get(config: RailLdvConfig, key: str) -> float:
    section, name = key.split(".")
    try:
        value = getattr(getattr(config, section), name)
    except AttributeError:
        raise InvalidParameterError(f"{key} is not a configuration key") from None
    if not isinstance(value, int | float) or not value > 0:
        raise InvalidParameterError(f"{key} = {value!r}: only positive numbers can be fitted")
    return float(value)


@dataclass(frozen=True, eq=False)
class _Target:
    """Measured band levels and RMS of one speed group."""

    speed_kmh: float
    levels: np.ndarray
    rms: float
    n_fft: int


@dataclass(frozen=True, eq=False)
class _PointTask:
    speed: SpeedTask
    target: _Target
    edges: np.ndarray
    rms_weight: float
    fs_hz: float


def _point_residual(task: _PointTask) -> np.ndarray:
    sim = simulate_speed(task.speed)
    freqs, spec = compare.asd(sim.velocity, task.fs_hz, task.target.n_fft)
    levels = compare.band_levels(freqs, spec, task.edges)
    band = np.log(levels / task.target.levels)
    return np.concatenate([np.nan_to_num(band, nan=0.0),
                           [task.rms_weight * math.log(nan_rms(sim.velocity)
                                                       / task.target.rms)]])


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """Fitted parameters, their uncertainties and identifiability, and the fit quality."""

    names: tuple[str, ...]
    keys: tuple[str, ...]
    initial: np.ndarray
    fitted: np.ndarray
    relative_uncertainty: np.ndarray
    correlation: np.ndarray
    singular_values: np.ndarray
    identifiable: np.ndarray
    reasons: list[str]
    rms_residual_initial: float
    rms_residual: float
    n_residuals: int
    n_evaluations: int
    config: RailLdvConfig
    speeds_kmh: list[float] = field(default_factory=list)
    message: str = ""

    def table(self):
        import pandas as pd

        return pd.DataFrame({
            "parameter": self.names, "key": self.keys, "initial": self.initial,
            "fitted": self.fitted, "ratio": self.fitted / self.initial,
            "relative_uncertainty": self.relative_uncertainty,
            "identifiable": self.identifiable, "note": self.reasons})

    def config_toml(self, base_preset: str | None) -> str:
        """``preset = ...`` plus the fitted keys: a config file the other commands load."""
        lines = [f'preset = "{base_preset or "vtrack"}"', ""]
        sections: dict[str, list[str]] = {}
        for key, value, ok in zip(self.keys, self.fitted, self.identifiable, strict=True):
            section, name = key.split(".")
            note = "" if ok else "  # not identifiable from the data: value unreliable"
            sections.setdefault(section, []).append(f"{name} = {value:.6g}{note}")
        for section, body in sections.items():
            lines += [f"[{section}]", *body, ""]
        return "\n".join(lines)


def _identifiability(jac: np.ndarray, residual: np.ndarray, max_rel: float):
    m, n = jac.shape
    s2 = float(residual @ residual) / max(m - n, 1)
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    sigma = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sigma, sigma)
    column = np.linalg.norm(jac, axis=0)
    ok, reasons = np.ones(n, bool), []
    for j in range(n):
        why = []
        if column[j] < 1e-6 * max(column.max(), 1e-300):
            why.append("no influence on the bands used")
        if sigma[j] > max_rel:
            why.append(f"relative uncertainty {sigma[j]:.2g} > {max_rel:g}")
        others = [abs(corr[j, k]) for k in range(n) if k != j and np.isfinite(corr[j, k])]
        if others and max(others) > 0.95:
            why.append(f"correlation {max(others):.3f} with another parameter")
        ok[j] = not why
        reasons.append("; ".join(why))
    return sigma, corr, np.linalg.svd(jac, compute_uv=False), ok, reasons


def calibrate(path: str | os.PathLike, params=("k_r", "k_s", "c_r", "c_s"),
              config: RailLdvConfig | str | None = None, *,
              options: ValidationOptions | dict[str, Any] | None = None,
              execution: Execution | None = None, bound_factor: float = 4.0,
              rms_weight: float = 3.0, fd_step: float = 0.02,
              max_relative_uncertainty: float = 0.25, max_evaluations: int = 30
              ) -> CalibrationResult:
    """Fit ``params`` to the trackside passes of a recording (module docstring)."""
    names = tuple(params)
    if not names or len(set(names)) != len(names):
        raise InvalidParameterError(f"params must name distinct parameters, got {params!r}")
    keys = tuple(parameter_key(p) for p in names)
    base = config if isinstance(config, RailLdvConfig) else load_config(config or LAB_PRESET)
    base = base.with_overrides({"track.support_scatter": 0.0})
    p0 = np.array([_get(base, k) for k in keys])
    opts = resolve_validation_options(options)
    data = read_measured(Path(path), base, opts)
    if not data.has_trackside:
        raise RecordingError(f"{path}: cannot calibrate: {NO_TRACKSIDE_MESSAGE}")
    if not data.passes:
        raise RecordingError(f"{path}: cannot calibrate: {data.message}")
    edges = compare.band_edges(opts.resolved_band_hz(base), opts.bands_per_octave)
    groups: dict[int, list] = {}
    for p in data.passes:
        groups.setdefault(speed_key(p.speed_kmh, opts.speed_bin_kmh), []).append(p)
    targets = []
    for passes in groups.values():
        n_fft = compare.fft_length(int(1.2 * max(p.velocity.size for p in passes)))
        freqs, meas = compare.mean_power_asd([p.velocity for p in passes], data.trackside_fs_hz,
                                             n_fft)
        rms = pooled_rms([p.velocity for p in passes])
        targets.append(_Target(float(np.mean([p.speed_kmh for p in passes])),
                               compare.band_levels(freqs, meas, edges), rms, n_fft))
    sleeper = (default_simulated_sleeper(base) if opts.simulated_sleeper is None
               else opts.simulated_sleeper)
    cache: dict[tuple, np.ndarray] = {}
    execution = execution or Execution(workers=1)

    def evaluate(thetas: list[np.ndarray]) -> list[np.ndarray]:
        todo = [t for t in thetas if tuple(np.round(t, 12)) not in cache]
        tasks = []
        for t in todo:
            cfg = base.with_overrides({k: float(v) for k, v in
                                       zip(keys, p0 * np.exp(t), strict=True)})
            for tg in targets:
                tasks.append(_PointTask(
                    SpeedTask(cfg, tg.speed_kmh, opts.seed, sleeper, opts.half_width_spacings,
                              opts.resolved_highpass_hz(base)),
                    tg, edges, rms_weight, data.trackside_fs_hz))
        results = run_tasks(_point_residual, tasks, execution)
        per = len(targets)
        for i, t in enumerate(todo):
            cache[tuple(np.round(t, 12))] = np.concatenate(results[i * per:(i + 1) * per])
        return [cache[tuple(np.round(t, 12))] for t in thetas]

    def fun(theta):
        return evaluate([np.asarray(theta)])[0]

    lim = math.log(bound_factor)

    def jac(theta):
        theta = np.asarray(theta)
        # step away from a bound so every point stays inside
        steps = np.where(theta + fd_step > lim, -fd_step, fd_step)
        points = [theta] + [theta + steps[j] * np.eye(theta.size)[j] for j in range(theta.size)]
        values = evaluate(points)
        return np.column_stack([(values[j + 1] - values[0]) / steps[j]
                                for j in range(theta.size)])

    theta0 = np.zeros(len(keys))
    r0 = fun(theta0)
    fit = least_squares(fun, theta0, jac=jac, bounds=(-lim, lim), max_nfev=max_evaluations,
                        x_scale=1.0, xtol=1e-6, ftol=1e-10)
    j_opt = jac(fit.x)
    sigma, corr, singular, ok, reasons = _identifiability(j_opt, fit.fun,
                                                          max_relative_uncertainty)
    fitted = p0 * np.exp(fit.x)
    at_bound = np.abs(np.abs(fit.x) - lim) < 1e-6
    for j in np.flatnonzero(at_bound):
        reasons[j] = "; ".join(filter(None, [reasons[j], "at the bound"]))
    cfg_fit = base.with_overrides({k: float(v) for k, v in zip(keys, fitted, strict=True)})
    return CalibrationResult(
        names, keys, p0, fitted, sigma, corr, singular, ok, reasons,
        nan_rms(r0), nan_rms(fit.fun), fit.fun.size,
        len(cache), cfg_fit, [t.speed_kmh for t in targets], fit.message)
