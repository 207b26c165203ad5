"""Blocked and parallel runs equal the serial one; batches survive bad files; one copy of rows."""

from __future__ import annotations

import shutil
import subprocess
import sys

import h5py
import numpy as np
import pandas as pd
import pytest
from _pipeline_data import SHORT, built

from railldv.parallel import Execution
from railldv.processing import blocks, passages
from railldv.processing.integrate import RecentWindows
from railldv.recording import SAMPLE_CHUNK_ROWS
from railldv.results import query, read_sleepers
from railldv.runs.outputs import recording_dir
from railldv.workflows import process_recording, process_recordings


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    return built(SHORT, tmp_path_factory.mktemp("short"))[0]


@pytest.fixture(scope="module")
def bad_files(short, tmp_path_factory):
    folder = tmp_path_factory.mktemp("bad")
    no_times = folder / "no_times.h5"
    shutil.copy(short, no_times)
    with h5py.File(no_times, "r+") as f:
        f.attrs["recording_id"] = "no-times"
        del f["camera/sleeper_times_s"]
    garbage = folder / "garbage.h5"
    garbage.write_bytes(b"not an HDF5 file\n")
    return no_times, garbage, folder / "missing.h5"


def _same(a, b):
    pd.testing.assert_frame_equal(a.sleepers, b.sleepers, check_exact=True)
    np.testing.assert_array_equal(a.spectra, b.spectra)
    np.testing.assert_array_equal(a.segment_rms_noise, b.segment_rms_noise)


def test_results_do_not_depend_on_blocks_or_workers(short):
    serial = process_recording(short, "ballasted", options={"block_sleepers": 64})
    assert len(serial.sleepers) == SHORT.n_sleepers
    _same(serial, process_recording(short, "ballasted", options={"block_sleepers": 5}))
    _same(serial, process_recording(short, "ballasted", options={"block_sleepers": 4},
                                    execution=Execution(workers=2)))
    _same(serial, process_recording(short, "ballasted", options={"block_sleepers": 3},
                                    execution=Execution(dask_local=2)))


def test_batch_reports_bad_files_and_processes_the_others(short, bad_files, tmp_path):
    no_times, garbage, missing = bad_files
    outcomes = process_recordings([no_times, short, garbage, missing], "ballasted",
                                  out_dir=tmp_path, execution=Execution(workers=1))
    assert [o.status for o in outcomes] == ["failed", "processed", "failed", "failed"]
    assert outcomes[0].message.startswith(str(no_times))
    assert "/camera/sleeper_times_s: dataset is missing" in outcomes[0].message
    assert outcomes[2].message.startswith(str(garbage))
    assert outcomes[3].message == f"{missing}: no such recording file"
    assert all("\n" not in o.message for o in outcomes)
    rows = read_sleepers(tmp_path / "railldv.duckdb")
    assert set(rows["recording_id"]) == {SHORT.recording_id}
    folder = recording_dir(tmp_path, SHORT.recording_id)
    for name in ("sleepers.parquet", "sleepers.csv", "run.json", "report.html", "config.toml",
                 "process.toml", "processing.json", "VERSION", "speed_spectrum.png",
                 "sleeper_details.png", "speed_boxplots.png", "spectral_features.parquet",
                 "spectral_features.csv", "along_line.png"):
        assert (folder / name).is_file(), name


def test_reprocessing_keeps_one_copy_and_skips_finished_runs(short, tmp_path):
    db = tmp_path / "r.duckdb"

    def run(**kw):
        [outcome] = process_recordings([short], "ballasted", out_dir=tmp_path, db_path=db,
                                       execution=Execution(workers=1), **kw)
        return outcome.status

    def counts():
        return (len(read_sleepers(db)),
                int(query(db, "SELECT count(*) AS n FROM recordings")["n"].iloc[0]))

    assert run() == "processed"
    assert counts() == (SHORT.n_sleepers, 1)
    assert run() == "skipped"  # same file, same configuration
    assert run(force=True) == "processed"
    assert counts() == (SHORT.n_sleepers, 1)
    assert run(options={"weighting": "centre"}) == "processed"  # another run key
    assert counts() == (SHORT.n_sleepers, 1)
    stored = query(db, "SELECT config_toml, status FROM recordings")
    assert 'weighting = "centre"' in stored["config_toml"].iloc[0]
    assert stored["status"].iloc[0] == "complete"
    assert (read_sleepers(db)["n_segments"] == 1).all()


def test_cli_one_line_per_bad_file_and_nonzero_exit(short, bad_files, tmp_path):
    no_times, garbage, missing = bad_files
    proc = subprocess.run(
        [sys.executable, "-m", "railldv", "process", str(no_times), str(short), str(garbage),
         str(missing), "--out", str(tmp_path), "--workers", "1"],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 3, proc.stderr
    for line, path in zip(lines, (no_times, garbage, missing), strict=True):
        assert line.startswith(f"error: {path}")
    assert "Traceback" not in proc.stderr
    assert f"{short}: {SHORT.n_sleepers} sleepers" in proc.stdout
    assert (recording_dir(tmp_path, SHORT.recording_id) / "report.html").is_file()


def test_reads_only_each_sleepers_span(short, monkeypatch):
    """Peak memory does not grow with the recording: no read is longer than one span."""
    reads: dict[str, list[int]] = {}
    original = h5py.Dataset.__getitem__

    def spy(self, key):
        out = original(self, key)
        if getattr(out, "ndim", 0) >= 1:
            reads.setdefault(self.name, []).append(out.shape[0])
        return out

    monkeypatch.setattr(h5py.Dataset, "__getitem__", spy)
    # The camera-free check streams the whole channel in blocks of READ_ROWS samples
    # (16 format chunks, 4 MB of float32; one chunk here, as this recording is shorter).
    monkeypatch.setattr(passages, "READ_ROWS", SAMPLE_CHUNK_ROWS)
    process_recording(short, "ballasted")
    assert max(reads["/ldv/velocity"]) <= SAMPLE_CHUNK_ROWS
    reads.clear()
    # integrated body windows are shared between the runs of one process
    # (processing.integrate.RecentWindows): start empty, so this run reads its own
    monkeypatch.setattr(blocks, "_RECENT_WINDOWS", RecentWindows(8))
    result = process_recording(short, "ballasted", options={"passage_check": False})
    plan = result.plan
    longest_span = max(plan.span(i)[1] - plan.span(i)[0] for i in range(plan.n_sleepers))
    assert max(reads["/ldv/velocity"]) <= longest_span
    assert len(reads["/ldv/velocity"]) == plan.n_sleepers  # one read per sleeper
    # Body acceleration: one integration window (2^17 samples) plus its two margins.
    margin = int(np.ceil(3 * 100e3 / result.summary.body_correction.highpass_hz))
    assert max(reads["/ldv/body_acceleration"]) <= (1 << 17) + 2 * margin


def test_interrupted_run_resumes_from_block_checkpoints(short, tmp_path, monkeypatch):
    from railldv.runs import batch, checkpoint

    def killed(*args, **kwargs):
        raise KeyboardInterrupt  # the run dies after its blocks, before any output

    options = {"block_sleepers": 4}
    monkeypatch.setattr(batch, "write_outputs", killed)
    with pytest.raises(KeyboardInterrupt):
        process_recording(short, "ballasted", out_dir=tmp_path, options=options)
    blocks = recording_dir(tmp_path, SHORT.recording_id) / ".blocks"
    assert len(list(blocks.glob("*.npz"))) == 3  # 12 sleepers in blocks of 4
    monkeypatch.undo()

    def recomputed(block):
        raise AssertionError("a finished block was computed again")

    monkeypatch.setattr(checkpoint, "process_block", recomputed)
    resumed = process_recording(short, "ballasted", out_dir=tmp_path, options=options,
                                db_path=tmp_path / "r.duckdb")
    monkeypatch.undo()
    _same(resumed, process_recording(short, "ballasted", options=options))
    assert not blocks.exists()  # removed once the outputs are written
    assert len(read_sleepers(tmp_path / "r.duckdb")) == SHORT.n_sleepers
