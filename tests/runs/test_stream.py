"""Sleeper rows streamed to the staged table block by block equal the in-memory result
(issue 19, item 5): same rows, CSV, database rows, summary, trackside rows and strip."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from _pipeline_data import LAB, SHORT, built

import railldv.fileio as fileio
from railldv.errors import StoreError
from railldv.oracles.processing import process_recording_monolithic
from railldv.parallel import Execution
from railldv.processing.blocks import process_block
from railldv.processing.combine import SpectrumStrip
from railldv.processing.options import resolve_options
from railldv.processing.pipeline import (
    block_tasks,
    prepare_recording,
    resolve_config,
    summary,
    trackside_frame,
)
from railldv.results import read_sleepers
from railldv.results.store import counted_run_info
from railldv.runs.outputs import spectral_table
from railldv.runs.stream import SleeperStream
from railldv.viz.recording import strip_levels
from railldv.workflows import process_recording, process_recordings


def test_blocks_streamed_in_any_order_give_the_monolithic_tables(tmp_path):
    path = built(LAB, tmp_path)[0]  # trackside accelerometers: the trackside rows too
    cfg, opts = resolve_config("vtrack-lab"), resolve_options({"block_sleepers": 3})
    reference = process_recording_monolithic(path, cfg, options=opts)
    prep = prepare_recording(path, cfg, opts)
    results = [process_block(t) for t in block_tasks(prep, cfg, opts)]
    assert len(results) > 3
    with SleeperStream(prep, opts, tmp_path / "out", cfg) as stream:
        for r in results[::-1]:  # the last first: every block waits for the one before
            stream.add(r)
        stream.finish(counted_run_info(prep.recording_id, prep.plan.n_sleepers, stream.n_ok,
                                       source_path=path, config_toml=""))
    table = pd.read_parquet(tmp_path / "out" / "sleepers.parquet")
    pd.testing.assert_frame_equal(table, reference.sleepers, check_exact=True)
    # flag_names "" is no flag (not NaN); an empty numeric field is NaN (e.g. no chainage)
    csv = pd.read_csv(tmp_path / "out" / "sleepers.csv", keep_default_na=False)
    for name in csv.columns[table.dtypes == "float64"]:
        csv[name] = pd.to_numeric(csv[name].replace("", np.nan))
    pd.testing.assert_frame_equal(csv.astype(table.dtypes), table, check_exact=True)
    assert stream.n_ok == int((reference.sleepers["snr_db"].notna()).sum())
    assert summary(prep, cfg, opts, stream.tally) == reference.summary
    assert reference.trackside is not None
    assert trackside_frame(prep, stream.tally).equals(reference.trackside)
    levels = strip_levels(stream.strip.mean_amplitude())
    assert np.array_equal(levels, strip_levels(reference.spectra), equal_nan=True)
    # the condition features, folded per block, equal those of the whole spectra array
    pd.testing.assert_frame_equal(stream.features.table(), spectral_table(reference),
                                  check_exact=True)


@pytest.mark.parametrize("n", [37, 5000])
def test_spectrum_strip_by_blocks_equals_the_strip_of_the_whole_array(n):
    rng = np.random.default_rng(n)
    spectra = rng.random((n, 7)).astype(np.float32)
    spectra[rng.random((n, 7)) < 0.1] = np.nan  # sleepers without a result
    spectra[rng.random((n, 7)) < 0.05] = 0.0  # no amplitude: left out of the mean
    spectra[:5] = np.nan  # a whole column (n > 2048: the first) without any
    cuts = np.unique(np.r_[0, rng.integers(1, n, 40), n])
    strip = SpectrumStrip(n, 7)
    order = rng.permutation(len(cuts) - 1)
    for i in order:
        strip.add(int(cuts[i]), spectra[cuts[i]:cuts[i + 1]])
    got, want = strip_levels(strip.mean_amplitude()), strip_levels(spectra)
    assert got.shape == want.shape == (min(n, 2048), 7)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


def test_a_batch_writes_the_rows_of_the_in_memory_result(tmp_path):
    path = built(SHORT, tmp_path)[0]
    reference = process_recording(path, "ballasted", options={"block_sleepers": 5})
    [outcome] = process_recordings([path], "ballasted", out_dir=tmp_path / "out",
                                   options={"block_sleepers": 2}, figures=False,
                                   execution=Execution(workers=2))
    assert outcome.status == "processed", outcome.message
    table = pd.read_parquet(outcome.outputs["sleepers"])
    pd.testing.assert_frame_equal(table, reference.sleepers, check_exact=True)
    rows = read_sleepers(tmp_path / "out" / "railldv.duckdb")
    pd.testing.assert_frame_equal(rows, reference.sleepers, check_dtype=False,
                                  check_exact=True)
    meta = json.loads((outcome.outputs["folder"] / "processing.json").read_text())
    assert meta["n_sleepers"] == SHORT.n_sleepers
    assert meta["separation_failures"] == reference.summary.separation_failures
    run = json.loads((outcome.outputs["folder"] / "run.json").read_text())
    assert run["n_sleepers_ok"] == int(reference.sleepers["snr_db"].notna().sum())


def test_table_writer_equals_write_table_and_leaves_nothing_on_failure(tmp_path,
                                                                       monkeypatch):
    monkeypatch.setattr(fileio, "PARQUET_ROW_GROUP", 4)  # groups cut across the frames
    frames = [pd.DataFrame({"sleeper": np.arange(a, b), "x": np.linspace(0, 1, b - a),
                            "name": [f"s{i}" if i % 3 else "" for i in range(a, b)]})
              for a, b in ((0, 3), (3, 4), (4, 13), (13, 14))]
    with fileio.TableWriter(tmp_path / "w", "t") as writer:
        for f in frames:
            writer.write(f)
        writer.metadata["railldv_run"] = "{}"
    whole = pd.concat(frames, ignore_index=True)
    fileio.write_table(whole, tmp_path / "ref", "t")
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "w" / "t.parquet"),
                                  pd.read_parquet(tmp_path / "ref" / "t.parquet"))
    assert (tmp_path / "w" / "t.csv").read_bytes() == (tmp_path / "ref" / "t.csv").read_bytes()
    import pyarrow.parquet as pq

    assert pq.read_metadata(tmp_path / "w" / "t.parquet").num_row_groups == 4  # 14 rows by 4
    assert pq.read_schema(tmp_path / "w" / "t.parquet").metadata[b"railldv_run"] == b"{}"
    with pytest.raises(RuntimeError, match="boom"), fileio.TableWriter(tmp_path / "f", "t") as w:
        w.write(frames[2])  # a group written, then the failure
        raise RuntimeError("boom")
    assert list((tmp_path / "f").iterdir()) == []
    with pytest.raises(StoreError, match="no rows"), fileio.TableWriter(tmp_path / "e", "t"):
        pass
    assert list((tmp_path / "e").iterdir()) == []
