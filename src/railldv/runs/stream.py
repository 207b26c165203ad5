"""One recording's sleeper rows streamed to its staged table as the blocks arrive.

``railldv process`` (a batch that does not keep its results) does not hold a recording's
per-segment arrays or spectra: every block result is, as it arrives,

- turned into its sleepers' result rows (step 6, :func:`railldv.processing.rows.sleeper_rows`,
  the same computation the in-memory :func:`~railldv.processing.pipeline.combine_blocks`
  runs on the whole recording) and appended, in sleeper order, to ``sleepers.parquet``
  and ``sleepers.csv`` in the recording's staging folder (:class:`railldv.fileio.TableWriter`:
  row groups of :data:`~railldv.fileio.PARQUET_ROW_GROUP` rows);
- folded into the spectrum strip of Fig. 9c-d (:class:`~railldv.processing.combine.SpectrumStrip`,
  at most 2048 columns) and the summary's counts (:class:`~railldv.processing.combine.BlockTally`).

Blocks that finish early wait for the ones before them (so the table is in sleeper
order); their spectra are folded and dropped at once. The database rows are inserted
from the staged Parquet file (:func:`railldv.results.store.store_table`), and the
figures and report read the numeric columns back from it (:class:`StreamedResult`).
So what the driver holds per sleeper is the segment plan (the tasks' inputs) and, while
drawing, ten numbers per sleeper; nothing per segment.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railldv.config import RailLdvConfig
from railldv.fileio import TableWriter
from railldv.processing.blocks import BlockResult, SleeperBlock
from railldv.processing.combine import BlockTally, SpectrumStrip
from railldv.processing.options import ProcessOptions, run_config_toml
from railldv.processing.pipeline import (
    PreparedRecording,
    block_tasks,
    spectrum_max_hz,
    summary,
    trackside_frame,
)
from railldv.processing.rows import sleeper_rows
from railldv.processing.spectrum import feature_band_edges_hz, spectral_features
from railldv.processing.summary import ProcessingSummary
from railldv.processing.sync import ClockSync
from railldv.results import SLEEPER_COLUMNS, QualityFlag, ResultsDatabase, RunInfo
from railldv.results.schema import RESULTS_SCHEMA_VERSION, spectral_feature_table
from railldv.results.store import counted_run_info, store_table, write_run_json
from railldv.runs.outputs import ExtraOutputs, recording_dir, run_message, write_run_files
from railldv.runs.publish import publish, staged

#: Columns the figures, the report and the summary read back (every one but the two
#: text columns: one string object per row is what the stream avoids holding).
READ_BACK_COLUMNS = tuple(c for c in SLEEPER_COLUMNS if c not in ("recording_id", "flag_names"))


@dataclass(frozen=True, eq=False)
class StreamedResult:
    """A recording whose rows are in its table; what the figures and report need of it.

    ``sleepers`` has :data:`READ_BACK_COLUMNS` of every row, in sleeper order;
    ``spectra`` is the strip of Fig. 9c-d: (columns, frequencies) mean amplitude of x1
    [m/s] on ``spectrum_freq_hz``, one column per sleeper up to 2048 sleepers, else
    2048 columns of consecutive sleepers (:class:`~railldv.processing.combine.SpectrumStrip`).
    """

    recording_id: str
    source_path: Path
    config: RailLdvConfig
    options: ProcessOptions
    sleepers: pd.DataFrame
    trackside: pd.DataFrame | None
    sync: ClockSync
    spectra: np.ndarray
    spectrum_freq_hz: np.ndarray
    summary: ProcessingSummary
    prepared: PreparedRecording
    #: per-sleeper band levels and centroid, folded per block (``spectra`` is a strip)
    spectral_features: pd.DataFrame | None = None

    def sleeper_block(self, sleeper: int) -> SleeperBlock:
        """The one-sleeper task of ``sleeper`` (to re-read and re-separate it, e.g. Fig. 10)."""
        opts = self.options.model_copy(update={"block_sleepers": 1})
        return block_tasks(self.prepared, self.config, opts, range(sleeper, sleeper + 1))[0]


class SleeperStream:
    """The fold of one recording's blocks (see the module docstring); a context manager
    whose table files appear in ``folder`` only when it is left without an exception."""

    def __init__(self, prep: PreparedRecording, options: ProcessOptions, folder: Path,
                 config: RailLdvConfig | None = None) -> None:
        n = prep.plan.n_sleepers
        self.features = None if config is None else FeatureFold(prep, config, options)
        self.prep = prep
        self.tally = BlockTally(n)
        self.strip = SpectrumStrip(n, options.spectrum_points)
        self.table = TableWriter(folder, "sleepers")
        self.n_ok = 0
        self._next = 0
        self._waiting: dict[int, BlockResult] = {}

    def __enter__(self) -> SleeperStream:
        self.table.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.table.__exit__(*exc)

    def add(self, block: BlockResult) -> None:
        """Fold one block (any order; each once)."""
        self.tally.add(block)
        self.strip.add(block.first_sleeper, block.spectra)
        if self.features is not None:
            self.features.add(block.first_sleeper, block.spectra)
        self._waiting[block.first_sleeper] = dataclasses.replace(
            block, spectra=np.empty((0, 0), np.float32), trackside_rows=[], messages=[])
        while self._next in self._waiting:
            ready = self._waiting.pop(self._next)
            rows = sleeper_rows(self.prep, ready.first_sleeper, ready.rms_vibration,
                                ready.rms_noise, ready.failed, ready.dominant_hz,
                                vibration_se=ready.vibration_se)
            self.n_ok += int(np.count_nonzero(
                (rows["flags"].to_numpy() & int(QualityFlag.NO_RESULT)) == 0))
            self.table.write(rows)
            self._next += len(rows)

    def finish(self, run: RunInfo) -> None:
        """Check every sleeper's block arrived; ``run`` goes into the table's metadata."""
        self.tally.check_complete()
        self.table.metadata["railldv_run"] = json.dumps(dataclasses.asdict(run))
        self.table.metadata["railldv_results_schema"] = str(RESULTS_SCHEMA_VERSION)


class FeatureFold:
    """The spectral features of ``spectral_features.parquet`` (band levels, centroid), one
    row per sleeper, computed from each block's spectra before the stream drops them."""

    def __init__(self, prep: PreparedRecording, config: RailLdvConfig,
                 options: ProcessOptions) -> None:
        n = prep.plan.n_sleepers
        sep = config.separation
        self.recording_id = prep.recording_id
        self.edges_hz = feature_band_edges_hz(sep.f_low_hz, sep.f_high_hz)
        self.freq_hz = np.linspace(0.0, spectrum_max_hz(
            config, prep.recording.ldv_velocity.fs_hz), options.spectrum_points)
        self.band_db = np.full((n, self.edges_hz.size - 1), np.nan)
        self.centroid_hz = np.full(n, np.nan)

    def add(self, first_sleeper: int, spectra: np.ndarray) -> None:
        if spectra.size == 0:
            return
        rows = slice(first_sleeper, first_sleeper + spectra.shape[0])
        self.band_db[rows], self.centroid_hz[rows] = spectral_features(
            self.freq_hz, spectra, self.edges_hz)

    def table(self) -> pd.DataFrame:
        return spectral_feature_table(self.recording_id, np.arange(self.centroid_hz.size),
                                      self.edges_hz, self.band_db, self.centroid_hz)


def read_back(table: Path) -> pd.DataFrame:
    """:data:`READ_BACK_COLUMNS` of the staged table, in sleeper order."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    frame = pq.read_table(table, columns=list(READ_BACK_COLUMNS), use_threads=False).to_pandas()
    # Arrow's allocator keeps freed buffers for reuse; the figures drawn next need the room.
    pa.default_memory_pool().release_unused()
    return frame


def write_streamed(prep: PreparedRecording, config: RailLdvConfig, options: ProcessOptions,
                   out_dir: Path, gather: Callable[[Callable[[BlockResult], None]], None], *,
                   database: ResultsDatabase | None, fingerprint: str | None,
                   extras: ExtraOutputs | None,
                   warnings: Callable[[], Sequence[Any]]) -> tuple[StreamedResult, dict[str, Path]]:
    """Stream the blocks ``gather(add)`` delivers into the recording's staged folder, write
    the other files, then publish the folder with the rows (:mod:`railldv.runs.publish`).

    ``warnings()`` gives the warnings to keep in ``processing.json`` (called after the
    blocks are in and before the figures: the list it returns may still grow).
    """
    final = recording_dir(out_dir, prep.recording_id)
    with staged(final) as staging:
        with SleeperStream(prep, options, staging, config) as stream:
            gather(stream.add)
            tally = stream.tally
            done = summary(prep, config, options, tally)
            result = StreamedResult(
                recording_id=prep.recording_id, source_path=prep.path, config=config,
                options=options, sleepers=pd.DataFrame(), trackside=trackside_frame(prep, tally),
                sync=prep.sync, spectra=stream.strip.mean_amplitude(),
                spectrum_freq_hz=np.linspace(0.0, spectrum_max_hz(
                    config, prep.recording.ldv_velocity.fs_hz), options.spectrum_points),
                summary=done, prepared=prep, spectral_features=stream.features.table())
            run = counted_run_info(prep.recording_id, prep.plan.n_sleepers, stream.n_ok,
                                   source_path=prep.path,
                                   config_toml=run_config_toml(config, options),
                                   message=run_message(result, fingerprint), folder=final.name)
            stream.finish(run)
        table = staging / "sleepers.parquet"
        result = dataclasses.replace(result, sleepers=read_back(table))
        names = write_run_files(result, staging, fingerprint, extras, warnings())
        write_run_json(staging, run)
    store = None if database is None else (
        lambda before_commit: store_table(database, table, run, before_commit))
    publish(staging, final, store)
    return result, {"folder": final, **{k: final / v for k, v in names.items()},
                    "sleepers": final / "sleepers.parquet"}
