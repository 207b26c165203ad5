"""Killed batches resume: SIGKILL of the main process or of a worker, then a rerun.

The database after kill + rerun must equal a clean run row for row (exact), with
one copy of every sleeper row and one ``recordings`` row per recording.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from railldv.io import write_recording
from railldv.parallel import Execution
from railldv.results import query, read_sleepers
from railldv.runs.outputs import recording_dir
from railldv.synthetic.simple import SimpleFieldSpec, simple_field_recording
from railldv.workflows import process_recordings

TESTS = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(TESTS))
import _tasks  # noqa: E402

N_RECORDINGS = 4
OPTIONS = {"block_sleepers": 3, "weighting": "centre"}
SET = ["--set", "process.block_sleepers=3", "--weighting", "centre"]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    folder = tmp_path_factory.mktemp("resume")
    paths = []
    for i in range(N_RECORDINGS):
        spec = SimpleFieldSpec(n_sleepers=12, speed_min_kmh=12.0, speed_max_kmh=25.0,
                               noise_bins=2, noise_bank_pitches=4, n_references=3,
                               recording_id=f"resume-{i}", seed=10 + i)
        paths.append(write_recording(folder / f"resume-{i}.h5", simple_field_recording(spec)))
    return paths


@pytest.fixture(scope="module")
def clean(recordings, tmp_path_factory):
    out = tmp_path_factory.mktemp("clean")
    outcomes = process_recordings(recordings, "ballasted", out_dir=out, options=OPTIONS,
                                  execution=Execution(workers=1))
    assert [o.status for o in outcomes] == ["processed"] * N_RECORDINGS
    return _tables(out / "railldv.duckdb")


def _tables(db: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    sleepers = read_sleepers(db)
    runs = query(db, "SELECT recording_id, status, n_sleepers, n_sleepers_ok, config_toml "
                     "FROM recordings ORDER BY recording_id")
    return sleepers, runs


def _assert_same_as_clean(db: Path, clean) -> None:
    sleepers, runs = _tables(db)
    assert not sleepers.duplicated(["recording_id", "sleeper"]).any()
    assert len(sleepers) == 12 * N_RECORDINGS
    pd.testing.assert_frame_equal(sleepers, clean[0], check_exact=True)
    pd.testing.assert_frame_equal(runs, clean[1], check_exact=True)


def _cli(recordings, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "railldv", "process", *map(str, recordings), "--out",
            str(out), *SET, *extra]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(TESTS.parent / "src"), str(TESTS), os.environ.get("PYTHONPATH", "")])}


def test_sigkill_of_the_main_process_then_rerun_equals_a_clean_run(recordings, clean,
                                                                   tmp_path):
    proc = subprocess.Popen(_cli(recordings, tmp_path, "--workers", "1"), env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    # Kill once the first recording is complete (its folder has no .blocks left and
    # the second recording has checkpointed at least one block), i.e. mid-batch.
    second = recording_dir(tmp_path, "resume-1") / ".blocks"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if second.is_dir() and any(second.glob("*.npz")):
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the batch finished before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    done = query(tmp_path / "railldv.duckdb", "SELECT recording_id FROM recordings")
    assert 1 <= len(done) < N_RECORDINGS  # killed mid-run, after the first one
    rerun = subprocess.run(_cli(recordings, tmp_path, "--workers", "1"), env=_env(),
                           capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert rerun.stdout.count("skipped") == len(done)
    _assert_same_as_clean(tmp_path / "railldv.duckdb", clean)


@pytest.mark.long
def test_a_worker_killed_once_is_replaced_and_the_batch_completes(recordings, clean,
                                                                  tmp_path, monkeypatch):
    from railldv.runs import checkpoint

    monkeypatch.setenv("RAILLDV_TEST_KILL_MARKER", str(tmp_path / "killed-once"))
    monkeypatch.setattr(checkpoint, "process_block_checkpointed", _tasks.kill_worker_once)
    outcomes = process_recordings(recordings, "ballasted", out_dir=tmp_path, options=OPTIONS,
                                  execution=Execution(workers=2))
    assert (tmp_path / "killed-once").is_file()  # a worker really died
    assert [o.status for o in outcomes] == ["processed"] * N_RECORDINGS, outcomes
    _assert_same_as_clean(tmp_path / "railldv.duckdb", clean)


@pytest.mark.long
def test_worker_deaths_beyond_the_retries_are_reported_and_a_rerun_completes(
        recordings, clean, tmp_path, monkeypatch):
    from railldv.runs import checkpoint

    original = checkpoint.process_block_checkpointed
    monkeypatch.setattr(checkpoint, "process_block_checkpointed", _tasks.kill_worker_always)
    first = process_recordings(recordings[:1], "ballasted", out_dir=tmp_path, options=OPTIONS,
                               execution=Execution(workers=2, retries=1))
    assert first[0].status == "failed"
    assert first[0].message.startswith(str(recordings[0]))
    assert "a worker process died" in first[0].message
    assert not (tmp_path / "railldv.duckdb").exists()  # nothing that looks complete
    monkeypatch.setattr(checkpoint, "process_block_checkpointed", original)
    outcomes = process_recordings(recordings, "ballasted", out_dir=tmp_path, options=OPTIONS,
                                  execution=Execution(workers=2))
    assert [o.status for o in outcomes] == ["processed"] * N_RECORDINGS
    _assert_same_as_clean(tmp_path / "railldv.duckdb", clean)


def test_a_failing_recording_does_not_block_the_others(recordings, clean, tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(Path(recordings[1]).read_bytes()[:5000])  # truncated copy
    paths = [recordings[0], bad, *recordings[1:]]
    outcomes = process_recordings(paths, "ballasted", out_dir=tmp_path, options=OPTIONS,
                                  execution=Execution(workers=2))
    assert [o.status for o in outcomes] == ["processed", "failed"] + ["processed"] * (
        N_RECORDINGS - 1)
    assert outcomes[1].message.startswith(str(bad))
    _assert_same_as_clean(tmp_path / "railldv.duckdb", clean)


def test_one_dask_cluster_serves_the_batch_and_equals_serial(recordings, clean, tmp_path,
                                                             monkeypatch):
    from railldv import parallel

    started = []
    original = parallel._dask_client
    monkeypatch.setattr(parallel, "_dask_client",
                        lambda ex: started.append(ex) or original(ex))
    outcomes = process_recordings(recordings[:3], "ballasted", out_dir=tmp_path,
                                  options=OPTIONS, execution=Execution(dask_local=2))
    assert [o.status for o in outcomes] == ["processed"] * 3
    assert len(started) == 1  # one LocalCluster for the three recordings
    sleepers, runs = _tables(tmp_path / "railldv.duckdb")
    keep = clean[0]["recording_id"].isin([f"resume-{i}" for i in range(3)])
    pd.testing.assert_frame_equal(sleepers, clean[0][keep].reset_index(drop=True),
                                  check_exact=True)
    pd.testing.assert_frame_equal(runs, clean[1].iloc[:3], check_exact=True)
