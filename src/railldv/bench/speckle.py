"""Speckle-noise simulator: output samples per second at 2 and 20 km/h.

Baseline: the straightforward method of Section 2.1 timed in the same run, i.e.
at every detector step the overlap area with every speckle of the pattern
(NumPy over speckles, :mod:`railldv.oracles.speckle`), Eq. 8, Eqs. 9-10, then
the same front end. It runs on a shorter duration and is compared per output
sample; its cost per step grows with the pattern length, so the ratio on a full
signal would be larger still.
"""

from __future__ import annotations

import time

from railldv.bench import BenchRow, best_time
from railldv.config import load_config


def _baseline(cfg, speed_kmh: float, duration_s: float, fs_hz: float) -> None:
    import numpy as np

    from railldv.oracles.speckle import brute_force_xi
    from railldv.speckle import simulate as sim

    plan = sim._plan(cfg, speed_kmh, fs_hz)
    t_out = np.arange(round(duration_s * fs_hz)) / fs_hz
    j_a, j_b = sim._step_range(plan, t_out[0], t_out[-1])
    half = sim._half(plan)
    pattern, _ = sim._pattern_for(plan, cfg, j_a, j_b, half, 0, 0)
    xi = brute_force_xi(pattern, plan.geometry, j_a - half - 1, j_b - j_a + 2 * half + 2,
                        cfg.speckle.wavelength_m, cfg.speckle.reference_phase_rad)
    filtered = sim.apply_front_end(xi, plan.taps)
    dt = plan.geometry.step_s
    plan.resample(filtered, (j_a - 0.5) * dt, dt, t_out)


def run(quick: bool = False) -> list[BenchRow]:
    from railldv.speckle import simulate_speckle

    cfg = load_config("vtrack")
    fs = cfg.ldv.sampling_rate_hz
    start = time.perf_counter()
    simulate_speckle(cfg, 2.0, 1e-3)  # compile or load the numba cache
    warm_s = time.perf_counter() - start
    rows: list[BenchRow] = []
    duration = 0.02 if quick else 0.2
    base_duration = 5e-4 if quick else 2e-3
    for speed in (2.0, 20.0):
        fast_s = best_time(lambda s=speed: simulate_speckle(cfg, s, duration),
                           repeat=3 if quick else 5)
        base_s = best_time(lambda s=speed: _baseline(cfg, s, base_duration, fs), repeat=1,
                           min_total_s=0.0)
        rows.append(BenchRow(
            suite="speckle",
            name=f"noise at {speed:g} km/h",
            throughput=duration * fs / fast_s,
            unit="samples/s",
            baseline=base_duration * fs / base_s,
            baseline_name="per-step loop over speckles",
            seconds=fast_s,
            notes=f"{duration * 1e3:g} ms signal; baseline on {base_duration * 1e3:g} ms",
            extra={"first_call_s": warm_s},
        ))
    sleeper_s = cfg.track.sleeper_width_m / (2.0 / 3.6)
    one = best_time(lambda: simulate_speckle(cfg, 2.0, sleeper_s, task=7), repeat=5)
    rows.append(BenchRow(
        suite="speckle",
        name="one sleeper at 2 km/h",
        throughput=1.0 / one,
        unit="sleepers/s",
        seconds=one,
        notes=f"{sleeper_s * 1e3:.0f} ms of signal in {one * 1e3:.1f} ms (goal < 20 ms)",
        extra={"ms_per_sleeper": one * 1e3},
    ))
    return rows
