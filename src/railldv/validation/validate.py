"""``validate_recording``: how close is the simulator to a measured track (Fig. 5)?

For every speed in the recording (speed groups of :mod:`railldv.validation.measured`)
the same configuration is simulated at that speed (:mod:`railldv.validation.simulated`,
one task per speed through :func:`railldv.parallel.run_tasks`) and compared:

- **sleeper vibration** (Fig. 5a-b): trackside velocity against simulated sleeper
  velocity over the same wheel-position window: RMS ratio, spectral log deviation and
  bias, log-spectrum correlation and spectral centroids over ``band_hz``
  (definitions in :mod:`railldv.validation.compare`);
- **speckle noise** (Fig. 5c-d): noise separated from the LDV centre segments against
  noise separated from simulated segments of the same lengths: the relative deviation
  of the standard deviations, ``(std_meas - std_sim) / std_sim``, and of the means of
  the mean amplitude spectral densities over ``noise_band_hz`` (0-10 kHz), the two
  figures the paper quotes (8.4 % and 10.6 %), plus a log deviation over 500 Hz bands.

The simulation's irregularity and speckle realisations are random (seed
``validation.seed``): the noise figures are statistical, never zero even for a
perfect model, and the vibration figures of a real track include the irregularity's
randomness.
"""

from __future__ import annotations

import math
import os
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railldv.config import LAB_PRESET, RailLdvConfig, load_config
from railldv.errors import InvalidParameterError
from railldv.metrics import nan_rms, pooled_rms
from railldv.parallel import Execution, run_tasks
from railldv.validation import compare
from railldv.validation.measured import MeasuredData, read_measured, speed_key
from railldv.validation.options import ValidationOptions, resolve_validation_options
from railldv.validation.simulated import SpeedTask, default_simulated_sleeper, simulate_speed

MIN_NOISE_SEGMENTS = 3
NOISE_BAND_WIDTH_HZ = 500.0


@dataclass(eq=False)
class SpeedSpectra:
    """Spectra and example signals of one speed, for the figures (filled in place while
    the rows are computed: an accumulator, not a result)."""

    speed_kmh: float
    vib_freq_hz: np.ndarray | None = None
    vib_measured: np.ndarray | None = None
    vib_simulated: np.ndarray | None = None
    vib_window_measured: np.ndarray | None = None
    vib_window_simulated: np.ndarray | None = None
    band_edges_hz: np.ndarray | None = None
    bands_measured: np.ndarray | None = None
    bands_simulated: np.ndarray | None = None
    noise_freq_hz: np.ndarray | None = None
    noise_measured: np.ndarray | None = None
    noise_simulated: np.ndarray | None = None
    noise_example_measured: np.ndarray | None = None
    noise_example_simulated: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class ValidationResult:
    """Per-speed deviations (``table``), spectra for figures, and what could not be done."""

    recording_id: str
    config: RailLdvConfig
    options: ValidationOptions
    table: pd.DataFrame
    spectra: list[SpeedSpectra] = field(default_factory=list)
    message: str | None = None
    fs_hz: float = math.nan

    @property
    def has_vibration(self) -> bool:
        return bool(self.table["n_passes"].gt(0).any()) if len(self.table) else False

    def bands(self) -> pd.DataFrame:
        """Band levels per speed: measured, simulated and ln(measured / simulated)."""
        rows = []
        for sp in self.spectra:
            if sp.bands_measured is None:
                continue
            e = sp.band_edges_hz
            for b in range(e.size - 1):
                m, s = float(sp.bands_measured[b]), float(sp.bands_simulated[b])
                rows.append({"speed_kmh": sp.speed_kmh, "band_low_hz": float(e[b]),
                             "band_high_hz": float(e[b + 1]), "measured_asd": m,
                             "simulated_asd": s, "log_ratio": math.log(m / s)
                             if m > 0 and s > 0 else math.nan})
        return pd.DataFrame(rows, columns=["speed_kmh", "band_low_hz", "band_high_hz",
                                           "measured_asd", "simulated_asd", "log_ratio"])

    def summary(self) -> dict[str, Any]:
        """Averages over speeds (absolute values of the signed deviations)."""
        t = self.table
        out: dict[str, Any] = {"recording_id": self.recording_id, "n_speeds": len(t),
                               "message": self.message}
        for name in ("noise_std_deviation", "noise_spectrum_deviation",
                     "spectral_log_deviation"):
            vals = t[name].abs().dropna() if len(t) else pd.Series(dtype=float)
            out[f"mean_abs_{name}"] = float(vals.mean()) if len(vals) else None
        vals = t["rms_ratio"].dropna() if len(t) else pd.Series(dtype=float)
        out["rms_ratio_geometric_mean"] = (float(np.exp(np.log(vals).mean())) if len(vals)
                                           else None)
        return out


def _groups(data: MeasuredData, bin_kmh: float) -> dict[int, dict[str, list]]:
    groups: dict[int, dict[str, list]] = defaultdict(lambda: {"passes": [], "noise": []})
    for p in data.passes:
        groups[speed_key(p.speed_kmh, bin_kmh)]["passes"].append(p)
    for s in data.noise_segments:
        groups[speed_key(s.speed_kmh, bin_kmh)]["noise"].append(s)
    return {k: g for k, g in sorted(groups.items())
            if g["passes"] or len(g["noise"]) >= MIN_NOISE_SEGMENTS}


def _spread(items: list, limit: int) -> list:
    if len(items) <= limit:
        return items
    return [items[int(i)] for i in np.unique(np.linspace(0, len(items) - 1, limit).round())]


def _measured_noise(data: MeasuredData, segments: list, config: RailLdvConfig) -> list:
    from railldv.io.hdf5 import read_ldv_chunk
    from railldv.separation import separate_batch

    pieces = [np.asarray(read_ldv_chunk(data.path, s.start, s.stop), float) for s in segments]
    return [s.noise for s in separate_batch(pieces, data.ldv_fs_hz, config.separation)]


def _vibration_row(passes: list, sim: np.ndarray, fs: float, edges: np.ndarray,
                   spectra: SpeedSpectra) -> dict[str, float]:
    n_fft = compare.fft_length(max(max(p.velocity.size for p in passes), sim.size))
    freqs, meas = compare.mean_power_asd([p.velocity for p in passes], fs, n_fft)
    _, simulated = compare.asd(sim, fs, n_fft)
    spectra.band_edges_hz = edges
    spectra.bands_measured = compare.band_levels(freqs, meas, edges)
    spectra.bands_simulated = compare.band_levels(freqs, simulated, edges)
    agree = compare.spectral_agreement(spectra.bands_measured, spectra.bands_simulated, edges)
    rms_meas = pooled_rms([p.velocity for p in passes])
    rms_sim = nan_rms(sim)
    spectra.vib_freq_hz, spectra.vib_measured, spectra.vib_simulated = freqs, meas, simulated
    spectra.vib_window_measured, spectra.vib_window_simulated = passes[0].velocity, sim
    return {"rms_measured_m_s": rms_meas, "rms_simulated_m_s": rms_sim,
            "rms_ratio": rms_meas / rms_sim, "spectral_log_deviation": agree.log_deviation,
            "spectral_log_bias": agree.log_bias, "log_spectrum_correlation": agree.log_correlation,
            "centroid_measured_hz": agree.centroid_measured_hz,
            "centroid_simulated_hz": agree.centroid_simulated_hz,
            "centroid_ratio": agree.centroid_ratio}


def _noise_row(measured: list, simulated: list, fs: float, band: tuple[float, float],
               spectra: SpeedSpectra) -> dict[str, float]:
    std_m = float(np.nanstd(np.concatenate(measured)))
    std_s = float(np.nanstd(np.concatenate(simulated)))
    n_fft = compare.fft_length(max(x.size for x in measured + simulated))
    freqs, _ = compare.asd(measured[0], fs, n_fft)
    mean_m = np.mean([compare.asd(x, fs, n_fft)[1] for x in measured], axis=0)
    mean_s = np.mean([compare.asd(x, fs, n_fft)[1] for x in simulated], axis=0)
    inside = (freqs >= band[0]) & (freqs <= band[1])
    edges = np.arange(band[0], band[1] + 1e-9, NOISE_BAND_WIDTH_HZ)
    log_dev = (compare.spectral_agreement(compare.band_levels(freqs, mean_m, edges),
                                          compare.band_levels(freqs, mean_s, edges),
                                          edges).log_deviation if edges.size > 1 else math.nan)
    spectra.noise_freq_hz, spectra.noise_measured, spectra.noise_simulated = freqs, mean_m, mean_s
    spectra.noise_example_measured, spectra.noise_example_simulated = measured[0], simulated[0]
    return {"noise_std_measured_m_s": std_m, "noise_std_simulated_m_s": std_s,
            "noise_std_deviation": compare.relative_deviation(std_m, std_s),
            "noise_spectrum_deviation": compare.relative_deviation(
                float(np.mean(mean_m[inside])), float(np.mean(mean_s[inside]))),
            "noise_spectrum_log_deviation": log_dev}


_VIB_COLUMNS = ("rms_measured_m_s", "rms_simulated_m_s", "rms_ratio", "spectral_log_deviation",
                "spectral_log_bias", "log_spectrum_correlation", "centroid_measured_hz",
                "centroid_simulated_hz", "centroid_ratio")
_NOISE_COLUMNS = ("noise_std_measured_m_s", "noise_std_simulated_m_s", "noise_std_deviation",
                  "noise_spectrum_deviation", "noise_spectrum_log_deviation")


def speed_tasks(config: RailLdvConfig, options: ValidationOptions, speeds: list[float],
                noise_lengths: list[tuple[int, ...]], vibration: list[bool]) -> list[SpeedTask]:
    """One simulation task per speed."""
    sleeper = (default_simulated_sleeper(config) if options.simulated_sleeper is None
               else options.simulated_sleeper)
    if not 0 <= sleeper < config.track.n_sleepers:
        raise InvalidParameterError(f"validation.simulated_sleeper = {sleeper} is outside "
                                    f"0..{config.track.n_sleepers - 1}")
    return [SpeedTask(config, float(v), options.seed, sleeper, options.half_width_spacings,
                      options.resolved_highpass_hz(config), vib, lengths)
            for v, lengths, vib in zip(speeds, noise_lengths, vibration, strict=True)]


def validate_recording(path: str | os.PathLike, config: RailLdvConfig | str | None = None, *,
                       options: ValidationOptions | dict[str, Any] | None = None,
                       execution: Execution | None = None,
                       progress=None) -> ValidationResult:
    """Compare a recording with the simulator at each of its speeds (module docstring).

    ``config`` is a config, preset name or TOML path (default ``vtrack-lab``);
    ``execution`` says where the per-speed simulations run (default serial).
    """
    cfg = config if isinstance(config, RailLdvConfig) else load_config(config or LAB_PRESET)
    opts = resolve_validation_options(options)
    data = read_measured(Path(path), cfg, opts)
    groups = _groups(data, opts.speed_bin_kmh)
    selected = {k: _spread(g["noise"], opts.max_noise_segments) for k, g in groups.items()}
    speeds = [float(np.mean([p.speed_kmh for p in g["passes"]] if g["passes"] else
                            [s.speed_kmh for s in g["noise"]])) for g in groups.values()]
    lengths = [tuple(s.stop - s.start for s in selected[k]) if len(selected[k])
               >= MIN_NOISE_SEGMENTS else () for k in groups]
    tasks = speed_tasks(cfg, opts, speeds, lengths, [bool(g["passes"]) for g in groups.values()])
    sims = run_tasks(simulate_speed, tasks, execution or Execution(workers=1), progress=progress)
    edges = compare.band_edges(opts.resolved_band_hz(cfg), opts.bands_per_octave)
    rows, spectra = [], []
    for (k, g), sim, v in zip(groups.items(), sims, speeds, strict=True):
        sp = SpeedSpectra(v)
        row: dict[str, Any] = {"speed_kmh": v, "n_passes": len(g["passes"]),
                               "n_noise_segments": len(sim.noise)}
        row.update(dict.fromkeys(_VIB_COLUMNS + _NOISE_COLUMNS, math.nan))
        if g["passes"]:
            row.update(_vibration_row(g["passes"], sim.velocity, data.trackside_fs_hz, edges, sp))
        if sim.noise:
            measured = _measured_noise(data, selected[k], cfg)
            row.update(_noise_row(measured, sim.noise, data.ldv_fs_hz, opts.noise_band_hz, sp))
        rows.append(row)
        spectra.append(sp)
    table = pd.DataFrame(rows, columns=["speed_kmh", "n_passes", "n_noise_segments",
                                        *_VIB_COLUMNS, *_NOISE_COLUMNS])
    return ValidationResult(data.recording_id, cfg, opts, table, spectra, data.message,
                            data.ldv_fs_hz)
