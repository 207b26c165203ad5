"""Driver memory is bounded per sleeper, not ~16 KB per sleeper (issue 19, item 5).

Each recording is 5 s of lazily generated signal (:mod:`railldv.synthetic.long`)
whose camera sleeper times are replaced by many closely spaced ones: the speeds
are so high that every segment is shorter than the separation's minimum, so every
sleeper is a fast ``NO_RESULT`` row, and what grows with the sleeper count is
only what the driver keeps per sleeper. The peak RSS (VmHWM) of a fresh
subprocess running the batch path with figures, report and database is measured.

Measured with this file (MiB; the three versions on one machine, one after the other,
except the first column, from the docs of that change):

=====================  ===============  =====================  ==========================
sleepers               before blocks    blocks combined as     rows streamed to the table
                       were combined    they arrive (main)     per block (runs.stream)
=====================  ===============  =====================  ==========================
1850 (200 s, 20 km/h)  356              393                    410
33 300 (1 h)           780 (2.19x)      456 (1.16x)            429-432 (1.04-1.05x)
100 000                1722             564                    457-469
per sleeper over 1850  14.6 kB          1.8 kB                 0.5-0.6 kB
=====================  ===============  =====================  ==========================

What still grows with the sleepers: the segment plan (the tasks' inputs, ~250 B per
sleeper) and, while the figures are drawn, the table's numeric columns read back.
Streaming costs ~17 MiB once (Arrow's Parquet writer and reader start before the
figures instead of after them).
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from railldv.io import write_recording
from railldv.results import QualityFlag
from railldv.synthetic.long import LongFieldSpec, long_field_recording

SRC = Path(__file__).resolve().parents[2] / "src"

_MEASURE = r"""
import json, sys
import pandas as pd
def hwm_kib():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM"):
            return int(line.split()[1])
path, out = sys.argv[1:3]
from railldv.workflows import process_recordings
[o] = process_recordings([path], "ballasted", out_dir=out)
assert o.status == "processed", o.message
flags = pd.read_parquet(o.outputs["sleepers"], columns=["flags"])["flags"].to_numpy()
print(json.dumps({"hwm_kib": hwm_kib(), "rows": len(flags),
                  "no_result": int(((flags & 32) != 0).sum())}))
"""

pytestmark = [pytest.mark.long,
              pytest.mark.skipif(not Path("/proc/self/status").is_file(),
                                 reason="needs /proc (Linux)")]


def _many_sleepers(folder: Path, n: int) -> Path:
    rec = long_field_recording(LongFieldSpec(duration_s=5.0, recording_id=f"many-{n}"))
    rec = dataclasses.replace(rec, camera_sleeper_times_s=np.linspace(0.2, 4.0, n))
    return write_recording(folder / f"many-{n}.h5", rec)


def _peak_mib(path: Path, out: Path) -> float:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC),
                                                        os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", _MEASURE, str(path), str(out)],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    n = int(path.stem.split("-")[1])
    assert QualityFlag.NO_RESULT == 32
    assert got["rows"] == got["no_result"] == n  # every sleeper is written, none has a result
    return got["hwm_kib"] / 1024


@pytest.fixture(scope="module")
def peaks(tmp_path_factory):
    """Driver peak RSS [MiB] by sleeper count: 200 s and 1 h at 20 km/h on 0.6 m sleepers
    (1850 and 33 300 sleepers) and 1e5."""
    folder = tmp_path_factory.mktemp("many")
    got = {n: _peak_mib(_many_sleepers(folder, n), folder / f"out-{n}")
           for n in (1850, 33_300, 100_000)}
    print("driver peak RSS [MiB] by sleepers: "
          + ", ".join(f"{n}: {mib:.0f}" for n, mib in got.items()))
    return got


def test_1e5_empty_sleepers_stay_under_a_fixed_peak(peaks):
    # Before: 1722 MiB, then 564 (blocks combined as they arrive); streamed rows: 457-469;
    # 539 with the camera-free check compiled and run in every process (+45 MiB at any size).
    assert peaks[100_000] < 580


def test_each_sleeper_costs_the_driver_under_1_kb(peaks):
    # Over the 200 s run's peak: 14.6 kB, then 1.8 kB per sleeper; streamed rows: 0.5-0.6 kB;
    # 0.90-0.91 kB with the passage features (measured with a warm numba cache: a cold one
    # compiles inside the 1850-sleeper run, raising its peak by ~50 MiB and hiding the slope).
    per_sleeper_kb = (peaks[100_000] - peaks[1850]) * 1024 * 1.024 / (100_000 - 1850)
    print(f"{per_sleeper_kb:.2f} kB per sleeper")
    assert per_sleeper_kb < 1.0


def test_an_hour_of_sleepers_peaks_within_1_2x_of_200_s(peaks):
    ratio = peaks[33_300] / peaks[1850]
    print(f"1 h / 200 s driver peak: {ratio:.3f}x")
    # Measured 1.04-1.05x (2.19x, then 1.16-1.19x before the rows streamed).
    assert ratio < 1.2
