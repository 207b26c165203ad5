"""Bench suite ``dynamics``: Newmark steps per second of the train-track simulator.

Each row times :func:`railldv.simulate_track` end to end (models, irregularity,
integration, TrackRun) and compares it per step with the straightforward numba
implementation of the same equations (:mod:`railldv.oracles.dynamics_numba`: the whole
system in dense matrices, K_eff^-1 once, fastmath like the production kernels), timed
in the same run on the first steps of the same pass: on ``vtrack`` (Table A1, 52 DOF)
at 2 and 20 km/h and on ``ballasted`` (93 DOF) at 20 and 160 km/h. The modal
(diagonalised) integrator and the NumPy-per-step reference are shown too. Times are
per pass over loops of passes, each at least :data:`LOOP_S` long, the best of
:data:`LOOPS` such loops after a warm-up run (a 20 km/h ``vtrack`` pass is only ~30 ms:
one hiccup of the machine should not decide its row); each row also gives the best CPU
time of the thread (steadier than wall time on a shared machine) and its ratio.
"""

from __future__ import annotations

import time
import warnings

from railldv.bench import BenchRow, best_wall_and_cpu
from railldv.config import load_config
from railldv.dynamics.simulate import prepare_pass, simulate_track
from railldv.oracles.dynamics import integrate_baseline_pass
from railldv.oracles.dynamics_numba import integrate_numba_baseline_pass

SUITE = "dynamics"
#: Loops of passes timed per row (the best is kept) and the least length of each [s].
LOOPS = 5
LOOP_S = 1.0


def looped_wall_and_cpu(fn, loops: int = LOOPS, loop_s: float = LOOP_S):
    """(wall, CPU time of this thread) per call of ``fn``: the best of ``loops`` loops of
    calls, each loop at least ``loop_s`` s of wall time."""
    best_wall = best_cpu = float("inf")
    for _ in range(loops):
        calls = 0
        start, start_cpu = time.perf_counter(), time.thread_time()
        while calls == 0 or time.perf_counter() - start < loop_s:
            fn()
            calls += 1
        best_wall = min(best_wall, (time.perf_counter() - start) / calls)
        best_cpu = min(best_cpu, (time.thread_time() - start_cpu) / calls)
    return best_wall, best_cpu


def _config(preset: str, x_end_m: float | None = None):
    cfg = load_config(preset)
    return cfg if x_end_m is None else cfg.with_overrides({"simulation.x_end_m": x_end_m})


def _baseline_steps_per_s(preset: str, speed_kmh: float, n_steps: int, loops: tuple,
                          numpy: bool = False):
    cfg = load_config(preset)
    length = min(n_steps * speed_kmh / 3.6 * cfg.simulation.time_step_s, cfg.x_end_m)
    setup = prepare_pass(cfg.with_overrides({"simulation.x_end_m": length}), speed_kmh)
    integrate = integrate_baseline_pass if numpy else integrate_numba_baseline_pass
    integrate(setup)  # warm-up (numba cache load)
    wall, cpu = (best_wall_and_cpu(lambda: integrate(setup), repeat=3, min_total_s=0.0)
                 if numpy else looped_wall_and_cpu(lambda: integrate(setup), *loops))
    n_steps = setup.x_contact.size - 1
    return n_steps / wall, n_steps / cpu


def _pass(preset: str, speed_kmh: float, x_end_m: float | None, method: str, loops: tuple):
    cfg = _config(preset, x_end_m)
    n_steps = prepare_pass(cfg, speed_kmh).x_contact.size - 1
    simulate_track(cfg, speed_kmh, method=method)  # warm-up: numba cache load, first touch
    wall, cpu = looped_wall_and_cpu(lambda: simulate_track(cfg, speed_kmh, method=method),
                                    *loops)
    return n_steps, wall, cpu


def run(quick: bool = False) -> list[BenchRow]:
    """Rows: end-to-end steps/s against the dense numba baseline of the same pass."""
    start = time.perf_counter()
    base_steps = 5000 if quick else 40000
    loops = (2, 0.05) if quick else (LOOPS, LOOP_S)
    cases = [("vtrack", 20.0, None, "structured"), ("vtrack", 20.0, None, "modal"),
             ("vtrack", 2.0, 0.6 if quick else None, "structured"),
             ("ballasted", 20.0, 3.0 if quick else None, "structured"),
             ("ballasted", 160.0, None, "structured")]
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the paper's 25 modes warn once: not news here
        baseline = {(p, v): _baseline_steps_per_s(p, v, base_steps, loops)
                    for p, v in {(c[0], c[1]) for c in cases}}
        numpy_rate = _baseline_steps_per_s("vtrack", 20.0, base_steps // 8, loops, numpy=True)[0]
        for preset, speed, x_end, method in cases:
            n_steps, seconds, cpu = _pass(preset, speed, x_end, method, loops)
            base_wall, base_cpu = baseline[preset, speed]
            extent = "full pass" if x_end is None else f"first {x_end} m"
            rows.append(BenchRow(
                suite=SUITE, name=f"{preset} {method} {speed:g} km/h",
                throughput=n_steps / seconds, unit="steps/s",
                baseline=base_wall, baseline_name="numba dense",
                seconds=seconds,
                notes=(f"{preset}, {extent}: {n_steps:,} steps, {seconds:.3f} s a pass (best "
                       f"{loops[1]:g} s loop of {loops[0]}); CPU time "
                       f"{n_steps / cpu:,.0f} steps/s, {n_steps / cpu / base_cpu:.1f}x"),
                extra={"steps": float(n_steps), "numpy_steps_per_s": numpy_rate,
                       "cpu_steps_per_s": n_steps / cpu, "baseline_cpu_steps_per_s": base_cpu},
            ))
    rows[-1].extra["suite_seconds"] = time.perf_counter() - start
    return rows
