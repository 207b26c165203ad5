"""Bench rows for the speed study: wall time of ``--quick`` and of the full default study.

The study is the main job; its baseline is the same study run serially in
this process (one core), so the ratio is the parallel speed-up on this
machine. ``quick=True`` times only the ``--quick`` study.
"""

from __future__ import annotations

import os
import tempfile
import time

from railldv.bench import BenchRow


def _time_study(settings, workers: int) -> float:
    from railldv.config import load_config
    from railldv.parallel import Execution
    from railldv.workflows import run_study

    config = load_config("vtrack")
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        run_study(config, settings, out, Execution(workers=workers))
        return time.perf_counter() - start


def run(quick: bool = False) -> list[BenchRow]:
    from railldv.studies import StudySettings, quick_settings

    cores = os.cpu_count() or 1
    rows = []
    cases = [("study --quick", quick_settings())]
    if not quick:
        cases.append(("full default study (1-20 km/h, 9 sleepers, sweeps)", StudySettings()))
    for name, settings in cases:
        n_tasks = len(settings.speeds_kmh) * settings.n_seeds
        parallel = _time_study(settings, workers=cores)
        serial = _time_study(settings, workers=1) if quick else None
        rows.append(BenchRow(
            suite="study", name=name, throughput=n_tasks / parallel, unit="speed runs/s",
            baseline=(n_tasks / serial) if serial else None,
            baseline_name="serial" if serial else "",
            seconds=parallel,
            notes=f"{parallel:.1f} s wall on {cores} cores (kernels cached)",
        ))
    return rows
