"""Scale: a long synthetic recording processed on 1 and 2 local workers.

The recording (1 hour at 100 kHz; 3 minutes with ``--quick``; the environment
variable ``RAILLDV_BENCH_SCALE_S`` sets another duration in seconds) is
generated lazily, chunk by chunk, and written chunked to a temporary folder
(:mod:`railldv.synthetic.long`). Each run is ``railldv process``'s
batch path (Gaussian weighting, outputs and database) in a fresh subprocess,
serial for 1 worker and a spawned process pool for 2. Rows: LDV samples per
second, peak RSS of the driver (VmHWM) and of the largest worker
(``RUSAGE_CHILDREN``), and the scaling efficiency throughput(2) / (2
throughput(1)). On a machine shared with other jobs the efficiency is a lower
bound.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from railldv.bench import BenchRow

_RUN = r"""
import json, resource, sys, time
from railldv.parallel import Execution
from railldv.workflows import process_recordings
path, out, workers = sys.argv[1], sys.argv[2], int(sys.argv[3])
start = time.perf_counter()
[o] = process_recordings([path], "ballasted", out_dir=out, execution=Execution(workers=workers))
seconds = time.perf_counter() - start
assert o.status == "processed", o.message
hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM"))
child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
print(json.dumps({"seconds": seconds, "driver_kib": hwm, "worker_kib": child}))
"""


def _duration_s(quick: bool) -> float:
    override = os.environ.get("RAILLDV_BENCH_SCALE_S")
    return float(override) if override else (180.0 if quick else 3600.0)


def _run(path: Path, out: Path, workers: int) -> dict[str, float]:
    src = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", _RUN, str(path), str(out), str(workers)],
                          capture_output=True, text=True, env=env, check=False)
    if proc.returncode != 0:
        from railldv.errors import RailLdvError

        raise RailLdvError(f"scale bench run on {workers} worker(s) failed: "
                           f"{proc.stderr.strip().splitlines()[-1:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run(quick: bool = False) -> list[BenchRow]:
    from railldv.io import write_recording
    from railldv.synthetic.long import LongFieldSpec, long_field_recording

    duration = _duration_s(quick)
    with tempfile.TemporaryDirectory(prefix="railldv-scale-") as tmp:
        folder = Path(tmp)
        spec = LongFieldSpec(duration_s=duration, recording_id=f"scale-{duration:g}s")
        start = time.perf_counter()
        rec = long_field_recording(spec)
        path = write_recording(folder / "scale.h5", rec)
        build_s = time.perf_counter() - start
        n_samples = rec.ldv_velocity.n_samples
        n_sleepers = len(rec.camera_sleeper_times_s)
        runs = {w: _run(path, folder / f"out-{w}", w) for w in (1, 2)}
    rows = []
    rate = {w: n_samples / r["seconds"] for w, r in runs.items()}
    for w, r in runs.items():
        # Serial runs in the driver: RUSAGE_CHILDREN then only sees helper processes.
        worker = (f"largest worker {r['worker_kib'] / 1024:.0f} MiB" if w > 1
                  else "serial, in the driver")
        rows.append(BenchRow(
            suite="scale", name=f"{duration:g} s recording, {w} worker(s)",
            throughput=rate[w], unit="LDV samples/s", seconds=r["seconds"],
            notes=(f"{n_sleepers} sleepers, {n_samples / 1e6:.0f} M samples at "
                   f"{spec.fs_hz / 1e3:g} kHz, Gaussian weighting; peak RSS driver "
                   f"{r['driver_kib'] / 1024:.0f} MiB, {worker}; built in {build_s:.0f} s"),
            extra={"driver_peak_rss_mib": r["driver_kib"] / 1024,
                   "worker_peak_rss_mib": r["worker_kib"] / 1024 if w > 1 else math.nan,
                   "recording_s": duration, "sleepers_per_s": n_sleepers / r["seconds"]}))
    efficiency = rate[2] / (2 * rate[1])
    rows.append(BenchRow(
        suite="scale", name="scaling efficiency, 2 workers", throughput=efficiency,
        unit="throughput(2) / (2 throughput(1))",
        notes="machine shared with other jobs: a lower bound"))
    return rows
