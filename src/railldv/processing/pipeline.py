"""Recording processing pipeline: one canonical recording to per-sleeper results.

:func:`process_recording` runs, for one file:

1. **validate** the whole file (:func:`read_recording`, lazy: no samples read);
2. **sleeper centres in the LDV clock**: the camera times mapped by the clock
   fit from the reference objects (:func:`synchronise`, offset and, with >= 3
   references, drift). Laboratory recordings (``/camera`` attr ``source =
   "encoder"``) recompute the times from ``/encoder/angle_rad``
   (:func:`sleeper_times_from_encoder`), one clock. Without a camera the
   sleeper passages are found in the LDV signal itself (camera-free mode,
   :mod:`railldv.processing.centres`); with one, that detection also runs as a
   check and its agreement with the camera is reported;
3. **speed** per sleeper from successive centres (uniform spacing d_s);
4. **segment plan**: Gaussian-weighted offset segments of d / v (adaptive: shortened
   by the uncertainty) per sleeper
   (Section 5.3, Fig. 12) whose width follows each centre's position uncertainty
   (clock fit, camera jitter, speed: :mod:`railldv.processing.uncertainty`;
   ``weighting = "adaptive"``, the default), with the paper's fixed width
   (``"paper"``), or the centre segment only (``"centre"``, Section 4);
5. **per sleeper**, in blocks of sleepers run as independent tasks
   (:mod:`railldv.processing.blocks`; serial, processes or Dask via
   :func:`railldv.parallel.run_tasks`): read only that sleeper's span, subtract
   the LDV's own vibration, separate each segment, per-segment RMS vibration,
   RMS noise, spectrum of x1, trackside correlation;
6. **combine** with the weights (SNR by Eq. 13 per segment, weighted in dB, as
   in the paper), dominant frequency, quality flags; a
   :func:`railldv.results.store.sleeper_table` frame.

Peak memory does not grow with the recording's length in samples: the driver
holds per-sleeper arrays only (about 1 kB per sleeper, most of it the spectrum
strip), filled block by block as the results arrive
(:class:`~railldv.processing.combine.BlockCombiner`); each task holds one
sleeper's span and two integration windows.
Writing figures, report and the results store is :mod:`railldv.runs.outputs`.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railldv.config import PROCESS_PRESET, RailLdvConfig, load_config
from railldv.errors import InvalidParameterError, RecordingError
from railldv.io.native import read_recording
from railldv.parallel import Execution, run_tasks
from railldv.processing.blocks import BlockResult, SleeperBlock, process_block
from railldv.processing.centres import SleeperCentres, sleeper_centres, trackside_rows
from railldv.processing.combine import BlockCombiner, BlockTally
from railldv.processing.options import ProcessOptions, resolve_options
from railldv.processing.quality import near_reference_mask
from railldv.processing.rows import sleeper_rows
from railldv.processing.segmentation import (
    DEFAULT_MIN_SAMPLES,
    SegmentPlan,
    gaussian_sigma_m,
    plan_segments,
)
from railldv.processing.speed import interval_outliers
from railldv.processing.summary import (
    BodyCorrectionSummary,
    ProcessingSummary,
    SpectrumSummary,
    SyncSummary,
    TracksideSummary,
)
from railldv.processing.sync import ClockSync
from railldv.processing.uncertainty import adaptive_plan_arguments, recording_centre_uncertainty
from railldv.recording import Recording
from railldv.units import KMH_PER_MS

Progress = Callable[[int, int], None]
"""``progress(sleepers_done, sleepers_total)``."""


@dataclass(eq=False)
class PreparedRecording:
    """A validated recording with its clock fit, sleeper centres, speeds and segment plan."""

    path: Path
    recording: Recording
    sync: ClockSync | None  # None: camera-free (sleepers found in the LDV signal)
    sync_warning: str | None
    centre_times_s: np.ndarray  # LDV clock
    speeds_m_s: np.ndarray
    plan: SegmentPlan
    position_sigma_m: np.ndarray  # uncertainty of each centre along the track
    camera_jitter_s: float  # estimated from the sleeper-time sequence
    chainage_m: np.ndarray  # of each sleeper on the line (NaN: the recording gives none)
    speed_jump: np.ndarray
    near_reference: np.ndarray
    lab_mode: bool
    body_correction: bool
    body_highpass_hz: float
    trackside_highpass_hz: float
    trackside: dict[int, tuple[int, ...]]  # sleeper -> accelerometer columns
    low_snr_db: float  # the LOW_SNR flag's threshold (ProcessOptions.low_snr_db)
    max_vibration_se: float  # UNCERTAIN_VIBRATION's (ProcessOptions.max_vibration_se)
    centres: SleeperCentres | None = None
    prepare_s: float = 0.0
    trackside_note: str | None = None  # why trackside accelerometers are not compared

    @property
    def recording_id(self) -> str:
        return self.recording.recording_id


@dataclass(frozen=True, eq=False)
class RecordingResult:
    """Everything processing one recording gives (per sleeper; no sample data).

    ``sleepers`` is the store's :func:`~railldv.results.sleeper_table` frame;
    ``trackside`` has one row per (sleeper, trackside accelerometer) or is None.
    The ``segment_*`` arrays are (n_sleepers, n_offsets); ``spectra`` holds the
    amplitude spectrum of x1 per sleeper on ``spectrum_freq_hz`` (Fig. 9c-d);
    ``summary`` says how it was processed.
    """

    recording_id: str
    source_path: Path
    config: RailLdvConfig
    options: ProcessOptions
    sleepers: pd.DataFrame
    trackside: pd.DataFrame | None
    sync: ClockSync | None  # None: camera-free
    plan: SegmentPlan
    segment_rms_vibration: np.ndarray
    segment_rms_noise: np.ndarray
    segment_failed: np.ndarray
    spectra: np.ndarray
    spectrum_freq_hz: np.ndarray
    summary: ProcessingSummary
    prepared: PreparedRecording | None = field(default=None, repr=False)

    @property
    def metadata(self) -> dict[str, Any]:
        """Deprecated: ``summary.to_dict()`` (the nested dict of railldv 0.1)."""
        warnings.warn("RecordingResult.metadata is deprecated; use the typed "
                      "RecordingResult.summary", DeprecationWarning, stacklevel=2)
        return self.summary.to_dict()

    def sleeper_block(self, sleeper: int) -> SleeperBlock:
        """The one-sleeper task of ``sleeper`` (to re-read and re-separate it, e.g. Fig. 10)."""
        if self.prepared is None:
            raise InvalidParameterError("this result does not keep its prepared recording")
        opts = self.options.model_copy(update={"block_sleepers": 1})
        return block_tasks(self.prepared, self.config, opts, range(sleeper, sleeper + 1))[0]


def resolve_config(config: RailLdvConfig | str | os.PathLike | None) -> RailLdvConfig:
    """A RailLdvConfig from a config, preset name or TOML path (None: ``ballasted``)."""
    if isinstance(config, RailLdvConfig):
        return config
    return load_config(PROCESS_PRESET if config is None else str(config))


def _check_band(config: RailLdvConfig, fs_hz: float, path: Path) -> None:
    sep = config.separation
    if not sep.f_high_hz < fs_hz / 2:
        raise InvalidParameterError(
            f"{path}: separation.f_high_hz ({sep.f_high_hz} Hz) must be below half the LDV "
            f"sampling rate ({fs_hz / 2:g} Hz)")


def prepare_recording(path: str | os.PathLike, config: RailLdvConfig,
                      options: ProcessOptions) -> PreparedRecording:
    """Steps 1-4: validate, clocks, centres, speeds, segment plan (no samples read)."""
    from railldv.separation.method import minimum_length

    path = Path(path)
    started = time.perf_counter()
    rec = read_recording(path, lazy=True)
    ldv = rec.ldv_velocity
    _check_band(config, ldv.fs_hz, path)
    found = sleeper_centres(rec, path, options)
    centres, speeds, sync = found.centre_times_s, found.speeds_m_s, found.sync
    lab = found.source == "encoder"
    spacing = rec.track.sleeper_spacing_m
    # camera-free centres, like the encoder's, are on the LDV clock: no clock map
    jitter, position_sigma = recording_centre_uncertainty(
        rec, sync, centres, speeds, lab or sync is None, found.time_sigma_s)
    plan = plan_segments(
        centres, speeds, fs_hz=ldv.fs_hz, n_samples=ldv.n_samples, t0_s=ldv.t0_s,
        sleeper_width_m=rec.track.sleeper_width_m, sleeper_spacing_m=spacing,
        n_offsets=options.offsets, neighbour_ratio=options.neighbour_ratio,
        min_samples=max(DEFAULT_MIN_SAMPLES, minimum_length(config.separation)),
        **(adaptive_plan_arguments(position_sigma, gaussian_sigma_m(
            spacing, options.neighbour_ratio), options)
           if options.weighting == "adaptive" else {}))
    near = (np.zeros(len(centres), bool)
            if lab or rec.ldv_reference_times_s is None else
            near_reference_mask(centres, speeds, rec.ldv_reference_times_s, spacing))
    body = {"auto": rec.body_acceleration is not None, "on": True, "off": False}[
        options.body_correction]
    if body and rec.body_acceleration is None:
        raise RecordingError(f"{path}: process.body_correction = 'on' but the recording has "
                             "no /ldv/body_acceleration")
    f_low = config.separation.f_low_hz
    side, side_note = trackside_rows(rec, found)
    return PreparedRecording(
        path=path, recording=rec, sync=sync, sync_warning=found.sync_warning,
        centre_times_s=centres, speeds_m_s=speeds, plan=plan,
        position_sigma_m=position_sigma, camera_jitter_s=jitter,
        chainage_m=_chainage(rec, len(centres)),
        speed_jump=interval_outliers(centres), near_reference=near, lab_mode=lab,
        body_correction=body, body_highpass_hz=options.integration_highpass_hz(f_low),
        trackside_highpass_hz=options.integration_highpass_hz(f_low, trackside=True),
        trackside=side, trackside_note=side_note, low_snr_db=options.low_snr_db,
        max_vibration_se=options.max_vibration_se, centres=found,
        prepare_s=time.perf_counter() - started)


def block_tasks(prep: PreparedRecording, config: RailLdvConfig, options: ProcessOptions,
                sleepers: range | None = None) -> list[SleeperBlock]:
    """The independent tasks: ``options.block_sleepers`` consecutive sleepers each."""
    plan, size = prep.plan, options.block_sleepers
    ldv = prep.recording.ldv_velocity
    tasks = []
    sleepers = range(0, plan.n_sleepers) if sleepers is None else sleepers
    for first in range(sleepers.start, sleepers.stop, size):
        rows = slice(first, min(first + size, sleepers.stop))
        side = {s - first: cols for s, cols in prep.trackside.items()
                if rows.start <= s < rows.stop}
        tasks.append(SleeperBlock(
            path=str(prep.path), first_sleeper=first, start=plan.start[rows],
            stop=plan.stop[rows], valid=plan.valid[rows], weights=plan.weights[rows],
            fs_hz=ldv.fs_hz, t0_s=ldv.t0_s, separation=config.separation,
            spectrum_max_hz=spectrum_max_hz(config, ldv.fs_hz),
            spectrum_points=options.spectrum_points, body_correction=prep.body_correction,
            body_highpass_hz=prep.body_highpass_hz, trackside=side,
            trackside_highpass_hz=prep.trackside_highpass_hz))
    return tasks


def spectrum_max_hz(config: RailLdvConfig, fs_hz: float) -> float:
    """Top of the spectrum strip: 2 f_H, at most 0.9 times the Nyquist frequency [Hz]."""
    return min(2.0 * config.separation.f_high_hz, 0.45 * fs_hz)


def run_blocks(tasks: list[Any], execution: Execution | None,
               progress: Progress | None = None,
               fn: Callable[[Any], BlockResult] = process_block,
               on_result: Callable[[int, BlockResult], None] | None = None,
               ) -> list[BlockResult | None]:
    """Run the block tasks (results in order) on ``execution``; ``progress`` counts sleepers.

    With ``on_result(index, result)`` each result goes there as it arrives and is not
    kept (the list returned holds None).
    """
    total = sum(t.n_sleepers for t in tasks)

    def on_task(done: int, n_tasks: int) -> None:
        # run_tasks says how many tasks finished, not which: blocks are of equal size
        # (but the last), so this is the sleeper count to within one block.
        if progress is not None:
            progress(round(total * done / n_tasks), total)

    execution = execution or Execution(workers=1)
    return run_tasks(fn, tasks, execution, progress=on_task, on_result=on_result)


def block_combiner(prep: PreparedRecording, options: ProcessOptions) -> BlockCombiner:
    """An empty :class:`BlockCombiner` for ``prep``'s segment plan."""
    plan = prep.plan
    return BlockCombiner(plan.n_sleepers, plan.start.shape[1], options.spectrum_points)


def combine_blocks(prep: PreparedRecording, config: RailLdvConfig, options: ProcessOptions,
                   results: Iterable[BlockResult] | BlockCombiner) -> RecordingResult:
    """Step 6: weighted metrics, flags and the results tables from the block results.

    ``results``: the block results (any order), or a :class:`BlockCombiner` they were
    added to as they arrived.
    """
    if isinstance(results, BlockCombiner):
        blocks = results
    else:
        blocks = block_combiner(prep, options)
        for r in results:
            blocks.add(r)
    blocks.check_complete()
    plan = prep.plan
    frame = sleeper_rows(prep, 0, blocks.rms_vibration, blocks.rms_noise, blocks.failed,
                         blocks.dominant_hz, vibration_se=blocks.vibration_se)
    ldv = prep.recording.ldv_velocity
    return RecordingResult(
        recording_id=prep.recording_id, source_path=prep.path, config=config,
        options=options, sleepers=frame, trackside=trackside_frame(prep, blocks),
        sync=prep.sync, plan=plan, segment_rms_vibration=blocks.rms_vibration,
        segment_rms_noise=blocks.rms_noise, segment_failed=blocks.failed,
        spectra=blocks.spectra,
        spectrum_freq_hz=np.linspace(0.0, spectrum_max_hz(config, ldv.fs_hz),
                                     options.spectrum_points),
        summary=summary(prep, config, options, blocks), prepared=prep)


def _chainage(rec: Recording, n_sleepers: int) -> np.ndarray:
    """Chainage of each result sleeper (NaN when the recording gives none)."""
    chainage = rec.chainage_m(None if rec.has_camera else n_sleepers)
    return chainage if len(chainage) == n_sleepers else np.full(n_sleepers, np.nan)


def trackside_frame(prep: PreparedRecording, blocks: BlockTally) -> pd.DataFrame | None:
    """The trackside comparison rows of the blocks, with their sleepers' speeds."""
    rows = blocks.trackside_rows
    if not rows:
        return None
    side = pd.DataFrame(rows).sort_values(["sleeper", "trackside_column"], kind="stable")
    side.insert(0, "recording_id", prep.recording_id)
    # The rows' own speed_kmh: the same product as in sleeper_rows, so the same bits.
    side["speed_kmh"] = prep.speeds_m_s[side["sleeper"].to_numpy()] * KMH_PER_MS
    return side.reset_index(drop=True)


def summary(prep: PreparedRecording, config: RailLdvConfig, options: ProcessOptions,
            blocks: BlockTally) -> ProcessingSummary:
    """How the recording was processed (from the prepared recording and the blocks' tally)."""
    rec, sync = prep.recording, prep.sync
    uncovered = blocks.n_body_uncovered
    messages = blocks.messages
    mode = ("laboratory (encoder)" if prep.lab_mode else
            "field (camera)" if sync is not None else "field (camera-free)")
    return ProcessingSummary(
        recording_id=rec.recording_id, mode=mode,
        n_sleepers=prep.plan.n_sleepers, ldv_fs_hz=rec.ldv_velocity.fs_hz,
        ldv_samples=rec.ldv_velocity.n_samples,
        sync=None if sync is None else SyncSummary(
            method=sync.method, offset_s=sync.offset_s, drift=sync.drift,
            max_abs_residual_s=sync.max_abs_residual_s, n_references=len(sync.residuals_s),
            exceeds_tolerance=sync.exceeds_tolerance, warning=prep.sync_warning),
        body_correction=BodyCorrectionSummary(
            used=prep.body_correction, setting=options.body_correction,
            channel_present=rec.body_acceleration is not None,
            highpass_hz=prep.body_highpass_hz if prep.body_correction else None,
            sleepers_not_fully_covered=uncovered),
        trackside=TracksideSummary(
            sleepers=tuple(sorted(prep.trackside)),
            highpass_hz=prep.trackside_highpass_hz if prep.trackside else None,
            note=prep.trackside_note),
        weighting=options.weighting, n_offsets=options.offsets,
        camera_jitter_s=prep.camera_jitter_s,
        separation_failures=blocks.n_failures,
        failure_messages=messages,
        spectrum=SpectrumSummary(f_max_hz=spectrum_max_hz(config, rec.ldv_velocity.fs_hz),
                                 points=options.spectrum_points),
        passages=None if prep.centres is None else prep.centres.summary())


def process_recording(path: str | os.PathLike,
                      config: RailLdvConfig | str | os.PathLike | None = None, *,
                      execution: Execution | None = None,
                      weighting: str | None = None,
                      options: ProcessOptions | dict[str, Any] | None = None,
                      progress: Progress | None = None) -> RecordingResult:
    """Process one recording into per-sleeper vibration, noise and SNR (nothing written).

    To write the results, figures and database rows as well, use
    :func:`railldv.process_recording` with ``out_dir`` (:mod:`railldv.workflows`).

    Parameters
    ----------
    path
        A canonical recording (``.h5``, format v1).
    config
        A :class:`RailLdvConfig`, preset name or TOML file (None: the processing default,
        :data:`railldv.config.PROCESS_PRESET`); its ``separation`` section sets Steps 1-3
        (f_L, f_H, P%, ARIMA orders).
    execution
        Where the sleeper blocks run (default: serial in this process).
    weighting
        ``"adaptive"`` (default: width from the measured uncertainty), ``"paper"``
        (Section 5.3's fixed Gaussian) or ``"centre"`` (Section 4); overrides
        ``options.weighting``.
    options
        :class:`ProcessOptions` (or a dict of its fields).
    progress
        Called as ``progress(sleepers_done, sleepers_total)``.

    Raises
    ------
    RecordingError
        The file is missing, invalid or inconsistent (the message names the file).
    """
    cfg = resolve_config(config)
    opts = resolve_options(options, weighting=weighting)
    prep = prepare_recording(path, cfg, opts)
    blocks = block_combiner(prep, opts)
    run_blocks(block_tasks(prep, cfg, opts), execution, progress,
               on_result=lambda _, result: blocks.add(result))
    return combine_blocks(prep, cfg, opts, blocks)
