"""Long recordings in bounded memory; blocked processing equals the monolithic reference.

Peak memory (VmHWM of a fresh subprocess running the batch path with outputs
and database) of a recording and of one 10x longer, both generated lazily and
written chunk by chunk (:mod:`railldv.synthetic.long`), must grow by
less than 20 %. The same measurement of the monolithic reference shows the
growth a whole-channel read gives (so the test can fail).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from _pipeline_data import SHORT, built

from railldv.io import write_recording
from railldv.oracles.processing import process_recording_monolithic
from railldv.processing.pipeline import process_recording
from railldv.synthetic.long import LongFieldSpec, long_field_recording

SRC = Path(__file__).resolve().parents[2] / "src"
BASE_S = 20.0

_MEASURE = r"""
import json, sys
def hwm_kib():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM"):
            return int(line.split()[1])
mode, path, out = sys.argv[1:4]
from railldv.workflows import process_recordings
from railldv.oracles.processing import process_recording_monolithic
if mode == "blocked":
    [o] = process_recordings([path], "ballasted", out_dir=out, options={"weighting": "centre"})
    assert o.status == "processed", o.message
else:
    process_recording_monolithic(path, "ballasted", weighting="centre")
print(json.dumps({"hwm_kib": hwm_kib()}))
"""


@pytest.fixture(scope="module")
def long_pair(tmp_path_factory):
    folder = tmp_path_factory.mktemp("long")
    paths = []
    for factor in (1, 10):
        spec = LongFieldSpec(duration_s=BASE_S * factor, recording_id=f"long-{factor}x")
        paths.append(write_recording(folder / f"long-{factor}x.h5", long_field_recording(spec)))
    return paths


def _peak_kib(mode: str, path: Path, out: Path) -> int:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC),
                                                        os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", _MEASURE, mode, str(path), str(out)],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])["hwm_kib"]


@pytest.mark.long
@pytest.mark.skipif(not Path("/proc/self/status").is_file(), reason="needs /proc (Linux)")
def test_peak_memory_does_not_grow_with_recording_length(long_pair, tmp_path):
    with h5py.File(long_pair[1], "r") as f:
        channel_mib = f["ldv/velocity"].nbytes / 2**20
    assert channel_mib > 70  # 10x: 2e7 float32 samples
    blocked = [_peak_kib("blocked", p, tmp_path / f"b{i}") for i, p in enumerate(long_pair)]
    growth = blocked[1] / blocked[0] - 1
    print(f"blocked peak RSS {blocked[0] / 1024:.0f} -> {blocked[1] / 1024:.0f} MiB "
          f"({100 * growth:+.1f} %)")
    assert growth < 0.20
    whole = [_peak_kib("monolithic", p, tmp_path / f"m{i}") for i, p in enumerate(long_pair)]
    print(f"monolithic peak RSS {whole[0] / 1024:.0f} -> {whole[1] / 1024:.0f} MiB")
    # The measurement sees a whole-channel read: at least 80 % of the extra samples' bytes
    # (the 10x channel minus the 1x one, which is a tenth of it).
    extra_mib = channel_mib * 0.9
    assert (whole[1] - whole[0]) / 1024 > 0.8 * extra_mib


def _max_diff(a, b) -> float:
    cols = ["time_s", "speed_kmh", "rms_vibration_m_s", "rms_noise_m_s", "snr_db",
            "dominant_frequency_hz"]
    assert (a.sleepers["flags"].to_numpy() == b.sleepers["flags"].to_numpy()).all()
    diffs = [np.nanmax(np.abs(a.sleepers[c].to_numpy() - b.sleepers[c].to_numpy()))
             for c in cols]
    for c in cols:  # NaN in the same places
        assert (a.sleepers[c].isna() == b.sleepers[c].isna()).all()
    return float(max(diffs))


def test_blocked_equals_monolithic_with_body_correction(tmp_path_factory):
    path = built(SHORT, tmp_path_factory.mktemp("short"))[0]
    reference = process_recording_monolithic(path, "ballasted")
    assert reference.summary.body_correction.used
    for size in (1, 5, 64):
        blocked = process_recording(path, "ballasted", options={"block_sleepers": size})
        diff = _max_diff(blocked, reference)
        print(f"block_sleepers={size}: max |blocked - monolithic| = {diff:.3g}")
        assert diff <= 1e-12
        np.testing.assert_allclose(blocked.spectra, reference.spectra, rtol=1e-6, atol=0)


def test_blocked_equals_monolithic_on_a_long_recording(long_pair):
    reference = process_recording_monolithic(long_pair[0], "ballasted", weighting="centre")
    assert len(reference.sleepers) > 150
    for size in (7, 64):
        blocked = process_recording(long_pair[0], "ballasted", weighting="centre",
                                    options={"block_sleepers": size})
        diff = _max_diff(blocked, reference)
        print(f"long, block_sleepers={size}: max |blocked - monolithic| = {diff:.3g}")
        assert diff <= 1e-12
