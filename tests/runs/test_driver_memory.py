"""Driver memory is bounded per sleeper, not ~16 KB per sleeper (issue 19, item 5).

Each recording is 5 s of lazily generated signal (:mod:`railldv.synthetic.long`)
whose camera sleeper times are replaced by many closely spaced ones: the speeds
are so high that every segment is shorter than the separation's minimum, so every
sleeper is a fast ``NO_RESULT`` row, and what grows with the sleeper count is
only what the driver keeps per sleeper. The peak RSS (VmHWM) of a fresh
subprocess running the batch path with figures, report and database is measured.

Measured with this file on the code before the change and after (MiB): 1e5
sleepers 1722 before (the spectrum strip's image ~13 KB per sleeper while it was
saved, the block results held beside their combined copies, one Parquet row
group), 549 after; the sleeper counts of a 200 s and a 1 h run at 20 km/h (1850
and 33 300): 356 -> 780 before (2.19x), 355 -> 420 after (1.18x). Per sleeper
over the first: 14.6 kB before, 2.1 kB after.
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

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").is_file(),
                                reason="needs /proc (Linux)")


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


def test_1e5_empty_sleepers_stay_under_a_fixed_peak(tmp_path):
    # Before: 1722 MiB; after: 549 MiB.
    peak = _peak_mib(_many_sleepers(tmp_path, 100_000), tmp_path / "out")
    print(f"1e5 empty sleepers: driver peak RSS {peak:.0f} MiB")
    assert peak < 1000


def test_an_hour_of_sleepers_peaks_within_1_2x_of_200_s(tmp_path):
    # 20 km/h on 0.6 m sleepers: 200 s pass 1850 sleepers, 1 h 33 300.
    short, long = (_peak_mib(_many_sleepers(tmp_path, n), tmp_path / f"out-{n}")
                   for n in (1850, 33_300))
    print(f"driver peak RSS {short:.0f} MiB (200 s of sleepers) -> {long:.0f} MiB (1 h), "
          f"{long / short:.3f}x")
    # Measured 1.18-1.19x (the goal is 1.2x; the old code: 2.19x). The bound leaves
    # room for allocator noise so the test does not flake; it still fails the old code.
    assert long / short < 1.25
