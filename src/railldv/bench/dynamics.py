"""Bench suite ``dynamics``: Newmark steps per second of the train-track simulator.

Each row times :func:`railldv.simulate_track` end to end (models, irregularity,
integration, TrackRun) on the Table A1 model (vtrack: 52 DOF) and compares it
per step with the NumPy-per-step baseline (:mod:`railldv.oracles.dynamics`,
timed in the same run on the first 1,500 (quick) or 6,000 steps of the same
pass). The modal (diagonalised) integrator is shown too, as the measured
alternative. Times are the best of several repeats after a warm-up run.
"""

from __future__ import annotations

import time

from railldv.bench import BenchRow, best_time
from railldv.config import load_config
from railldv.dynamics.simulate import prepare_pass, simulate_track
from railldv.oracles.dynamics import integrate_baseline_pass

SUITE = "dynamics"


def _baseline_steps_per_s(speed_kmh: float, n_steps: int) -> float:
    cfg = load_config("vtrack")
    length = n_steps * speed_kmh / 3.6 * cfg.simulation.time_step_s
    setup = prepare_pass(cfg.with_overrides({"simulation.x_end_m": length}), speed_kmh)
    seconds = best_time(lambda: integrate_baseline_pass(setup), repeat=3, min_total_s=0.0)
    return (setup.x_contact.size - 1) / seconds


def _pass(speed_kmh: float, x_end_m: float | None, method: str = "structured"):
    cfg = load_config("vtrack")
    if x_end_m is not None:
        cfg = cfg.with_overrides({"simulation.x_end_m": x_end_m})
    n_steps = prepare_pass(cfg, speed_kmh).x_contact.size - 1
    simulate_track(cfg, speed_kmh, method=method)  # warm-up: numba cache load, first touch
    seconds = best_time(lambda: simulate_track(cfg, speed_kmh, method=method), repeat=5,
                        min_total_s=1.0)
    return n_steps, seconds


def run(quick: bool = False) -> list[BenchRow]:
    """Rows: steps/s at 2 and 20 km/h (structured, modal) vs the baseline; a 20 km/h pass."""
    start = time.perf_counter()
    base_steps = 1500 if quick else 6000
    baseline = {v: _baseline_steps_per_s(v, base_steps) for v in (2.0, 20.0)}
    rows = []
    cases = [(20.0, None, "structured"), (20.0, None, "modal"),
             (2.0, 0.6 if quick else None, "structured")]
    if not quick:
        cases.append((2.0, None, "modal"))
    for speed, x_end, method in cases:
        n_steps, seconds = _pass(speed, x_end, method)
        extent = "full pass" if x_end is None else f"first {x_end} m"
        rows.append(BenchRow(
            suite=SUITE, name=f"{method} {speed:g} km/h", throughput=n_steps / seconds,
            unit="steps/s", baseline=baseline[speed], baseline_name="numpy",
            seconds=seconds,
            notes=f"vtrack, {extent}: {n_steps:,} steps, {seconds:.3f} s",
            extra={"steps": float(n_steps)},
        ))
        if method == "structured" and speed == 20.0:
            baseline_pass_s = n_steps / baseline[speed]
            rows.append(BenchRow(
                suite=SUITE, name="20 km/h pass", throughput=1.0 / seconds, unit="passes/s",
                baseline=1.0 / baseline_pass_s, baseline_name="numpy, per step",
                seconds=seconds,
                notes=f"{seconds:.3f} s per pass (baseline {baseline_pass_s:.1f} s)",
            ))
    rows[-1].extra["suite_seconds"] = time.perf_counter() - start
    return rows
