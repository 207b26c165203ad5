"""One parallel task of the pipeline: a block of consecutive sleepers.

:func:`process_block` is a module-level function of a small picklable
:class:`SleeperBlock` (the file path, the block's rows of the segment plan and
the parameters), so it runs unchanged in this process, in a local process pool
or on a Dask worker. The task opens the recording itself and, per sleeper,
reads only the samples spanning that sleeper's segments (plus, for the
integrated body and trackside accelerations, the fixed integration windows
they fall in; see :mod:`railldv.processing.integrate`). Nothing a sleeper's
result depends on is shared with its neighbours, so results are identical for
any block size and any number of workers.

Per sleeper:

1. LDV velocity of the span; with body correction, minus the integrated
   ``/ldv/body_acceleration`` (mean of its columns) at the LDV sample times.
2. The separation (Steps 1-3) on every valid offset segment, in one batch call;
   if the batch fails, segment by segment, and a segment that still fails is
   marked failed (``SEPARATION_FAILED``) and left out.
3. Per segment: RMS of the vibration x2 and NaN-aware RMS of the noise xi
   (NaN at dropouts), the relative standard error of x2's mean square
   (:func:`~railldv.processing.quality.vibration_mean_square_se`); the power
   spectrum of the imputed signal x1.
4. For a sleeper with a trackside accelerometer: the integrated trackside
   velocity at the LDV sample times, band-passed like Step 3
   (:func:`railldv.separation.filters.band_pass`), and its Pearson
   correlation with x2 on the centre segment (the one on the sleeper, as in
   Fig. 8) with both RMS values, and the weighted mean correlation over all
   offset segments (lower: the outer segments look at the ballast).
"""

from __future__ import annotations

import math
import os
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import h5py
import numpy as np

from railldv.config import SeparationParams
from railldv.errors import RailLdvError, RecordingError
from railldv.metrics import nan_pearson_correlation, nan_rms
from railldv.processing.integrate import RecentWindows, WindowedIntegrator
from railldv.processing.segment_metrics import segment_metrics
from railldv.processing.spectrum import dominant_frequency, segment_power, weighted_amplitude

#: Core length of an integration window [samples of the accelerometer channel].
INTEGRATION_WINDOW = 1 << 17
#: Integrated body/trackside windows kept in this process for the next block task: the
#: first window of a block is usually the last of the block before (8 of 88 windows of
#: the bench recording were integrated twice). 8 windows: about 10 MB.
_RECENT_WINDOWS = RecentWindows(8)
#: Failure messages kept per block (the count is always exact).
MAX_MESSAGES = 5
#: What a failing segment may raise (bad input, or a numerical failure of the ARIMA fit);
#: anything else is a bug and stops the run.
_SEPARATION_ERRORS = (RailLdvError, ArithmeticError, ValueError, np.linalg.LinAlgError)


@dataclass(frozen=True, eq=False)
class SleeperBlock:
    """Everything one task needs: where to read, which sleepers, how to process them.

    ``start``, ``stop``, ``valid`` and ``weights`` are the block's rows of the
    :class:`~railldv.processing.segmentation.SegmentPlan` (LDV sample indices).
    ``trackside`` maps a row of the block to the accelerometer columns on it.
    """

    path: str
    first_sleeper: int
    start: np.ndarray
    stop: np.ndarray
    valid: np.ndarray
    weights: np.ndarray
    fs_hz: float
    t0_s: float
    separation: SeparationParams
    spectrum_max_hz: float
    spectrum_points: int
    body_correction: bool = False
    body_highpass_hz: float = 5.0
    trackside: dict[int, tuple[int, ...]] = field(default_factory=dict)
    trackside_highpass_hz: float = 5.0

    @property
    def n_sleepers(self) -> int:
        return int(self.start.shape[0])


@dataclass(eq=False)
class BlockResult:
    """Per-segment metrics of one block (arrays have the block's rows)."""

    first_sleeper: int
    rms_vibration: np.ndarray  # (n, n_offsets) [m/s]
    rms_noise: np.ndarray  # (n, n_offsets) [m/s]
    vibration_se: np.ndarray  # (n, n_offsets) relative standard error of x2's mean square
    failed: np.ndarray  # (n, n_offsets) bool
    spectra: np.ndarray  # (n, points) float32 amplitude of x1 [m/s]
    dominant_hz: np.ndarray  # (n,)
    body_uncovered: np.ndarray  # (n,) bool: body correction impossible (outside channel)
    trackside_rows: list[dict[str, Any]] = field(default_factory=list)
    n_failures: int = 0
    messages: list[str] = field(default_factory=list)


class RecordingReader:
    """Open recording for one task: LDV spans, integrated body and trackside velocity."""

    def __init__(self, path: str | os.PathLike, *, body_highpass_hz: float | None = None,
                 trackside_highpass_hz: float | None = None, whole: bool = False) -> None:
        # whole=True reads every channel into memory once and cuts the spans from there:
        # the monolithic reference (railldv.oracles.processing), not for production.
        self.path = str(path)
        self.whole = whole
        try:
            self.file = h5py.File(self.path, "r")
            self.ldv = self.file["ldv/velocity"]
        except (OSError, KeyError) as exc:
            raise RecordingError(f"{self.path}: cannot open /ldv/velocity ({exc})") from exc
        self.ldv_attrs = dict(self.ldv.attrs)
        stat = os.stat(self.path)
        # names this file's contents for the windows shared between tasks (a rewritten
        # file has a new size or modification time)
        self.identity = (os.path.realpath(self.path), stat.st_dev, stat.st_ino, stat.st_size,
                         stat.st_mtime_ns)
        if whole:
            self.ldv = self.ldv[()]
        self.ldv_fs = float(self.ldv_attrs["fs_hz"])
        self.ldv_t0 = float(self.ldv_attrs.get("t0_s", 0.0))
        self.body = self._integrator("ldv/body_acceleration", None, body_highpass_hz)
        self._side: dict[int, WindowedIntegrator] = {}
        self._side_highpass = trackside_highpass_hz

    def close(self) -> None:
        self.file.close()

    def __enter__(self) -> RecordingReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _integrator(self, name: str, column: int | None,
                    highpass_hz: float | None) -> tuple[WindowedIntegrator, float] | None:
        if highpass_hz is None or name not in self.file:
            return None
        ds = self.file[name]
        fs, t0 = float(ds.attrs["fs_hz"]), float(ds.attrs.get("t0_s", 0.0))
        if self.whole:
            ds = ds[()]

        def read(lo: int, hi: int) -> np.ndarray:
            return ds[lo:hi] if column is None else ds[lo:hi, column]

        # The monolithic reference keeps its own windows: it checks the blocked path.
        return (WindowedIntegrator(read, ds.shape[0], fs, highpass_hz,
                                   window=INTEGRATION_WINDOW,
                                   shared=None if self.whole else _RECENT_WINDOWS,
                                   channel=(self.identity, name, column)), t0)

    def ldv_times(self, lo: int, hi: int) -> np.ndarray:
        return self.ldv_t0 + np.arange(lo, hi) / self.ldv_fs

    def ldv_span(self, lo: int, hi: int, *, body_correction: bool) -> tuple[np.ndarray, bool]:
        """LDV samples ``lo:hi`` [m/s], body-corrected if asked; (samples, fully corrected)."""
        x = np.asarray(self.ldv[lo:hi], float)
        if not body_correction or self.body is None:
            return x, not body_correction
        integrator, t0 = self.body
        body = integrator.velocity_at(t0, self.ldv_times(lo, hi))
        covered = np.isfinite(body)
        x[covered] -= body[covered]
        return x, bool(covered.all())

    def trackside_velocity(self, column: int, lo: int, hi: int) -> np.ndarray:
        """Integrated trackside velocity of ``column`` at LDV samples ``lo:hi`` (NaN outside)."""
        if column not in self._side:
            found = self._integrator("trackside/acceleration", column, self._side_highpass)
            if found is None:
                raise RecordingError(f"{self.path}: /trackside/acceleration is missing")
            self._side[column] = found
        integrator, t0 = self._side[column]
        return integrator.velocity_at(t0, self.ldv_times(lo, hi))


@lru_cache(maxsize=1)
def _thread_controller() -> Any:
    from threadpoolctl import ThreadpoolController

    import railldv.separation  # noqa: F401  (every library a task calls is loaded first)

    return ThreadpoolController()


def one_thread() -> AbstractContextManager:
    """``threadpool_limits(limits=1)`` without finding the libraries anew on every call
    (5 ms a block: 1 % of the pipeline)."""
    return _thread_controller().limit(limits=1)


def _separate_segments(segments: list[np.ndarray], fs_hz: float, params: SeparationParams,
                       messages: list[str]) -> list[Any]:
    """Separation of each segment, None where it fails (batch first, then one by one)."""
    from railldv.separation import separate, separate_batch

    try:
        return separate_batch(segments, fs_hz, params)
    except _SEPARATION_ERRORS:
        pass
    out: list[Any] = []
    for seg in segments:
        try:
            out.append(separate(seg, fs_hz, params))
        except _SEPARATION_ERRORS as exc:
            messages.append(f"{type(exc).__name__}: {exc}")
            out.append(None)
    return out


def process_block(block: SleeperBlock, *, whole_channel: bool = False) -> BlockResult:
    """Separate and measure every sleeper of ``block`` (see the module docstring).

    ``whole_channel=True`` reads the channels whole first (the monolithic reference of
    :mod:`railldv.oracles.processing`; same results, memory grows with the file).
    """
    n, n_off = block.start.shape
    result = BlockResult(
        first_sleeper=block.first_sleeper,
        rms_vibration=np.full((n, n_off), np.nan), rms_noise=np.full((n, n_off), np.nan),
        vibration_se=np.full((n, n_off), np.nan),
        failed=np.zeros((n, n_off), bool),
        spectra=np.full((n, block.spectrum_points), np.nan, np.float32),
        dominant_hz=np.full(n, np.nan), body_uncovered=np.zeros(n, bool))
    params = block.separation
    freq = np.linspace(0.0, block.spectrum_max_hz, block.spectrum_points)
    # One BLAS/FFT thread per task: parallelism comes from running tasks side by side.
    with one_thread(), RecordingReader(block.path,
                         body_highpass_hz=block.body_highpass_hz if block.body_correction
                         else None,
                         trackside_highpass_hz=block.trackside_highpass_hz,
                         whole=whole_channel) as reader:
        for row in range(n):
            _process_sleeper(reader, block, row, result, freq, params)
    return result


def _process_sleeper(reader: RecordingReader, block: SleeperBlock, row: int,
                     result: BlockResult, freq: np.ndarray, params: SeparationParams) -> None:
    ks = np.flatnonzero(block.valid[row])
    if ks.size == 0:
        return
    lo = int(block.start[row, ks].min())
    hi = int(block.stop[row, ks].max())
    x, covered = reader.ldv_span(lo, hi, body_correction=block.body_correction)
    result.body_uncovered[row] = not covered
    segments = [x[block.start[row, k] - lo: block.stop[row, k] - lo] for k in ks]
    messages: list[str] = []
    separations = _separate_segments(segments, block.fs_hz, params, messages)
    result.n_failures += len(messages)
    result.messages.extend(messages[: max(0, MAX_MESSAGES - len(result.messages))])
    weights, used = [], []
    for k, sep in zip(ks, separations, strict=True):
        if sep is None:
            result.failed[row, k] = True
            continue
        vib, noise, vib_se = segment_metrics(sep.vibration, sep.noise)
        if not (math.isfinite(vib) and math.isfinite(noise)):
            result.failed[row, k] = True
            continue
        result.rms_vibration[row, k] = vib
        result.rms_noise[row, k] = noise
        result.vibration_se[row, k] = vib_se
        weights.append(block.weights[row, k])
        used.append((k, sep))
    if used:
        # A sleeper's segments all have d / v samples: one zoom FFT for all of them.
        power = segment_power(np.stack([sep.imputed for _, sep in used]), block.fs_hz,
                              block.spectrum_max_hz, block.spectrum_points)
        amplitude = weighted_amplitude(power, np.array(weights))
        result.spectra[row] = amplitude.astype(np.float32)
        result.dominant_hz[row] = dominant_frequency(freq, amplitude, params.f_low_hz,
                                                     params.f_high_hz)
    for column in block.trackside.get(row, ()):
        result.trackside_rows.append(
            _trackside_row(reader, block, row, column, used, lo, hi))


def _trackside_row(reader: RecordingReader, block: SleeperBlock, row: int, column: int,
                   used: list[tuple[int, Any]], lo: int, hi: int) -> dict[str, Any]:
    """Fig. 8 comparison on the centre segment (on the sleeper), and weighted over offsets."""
    from railldv.separation.filters import band_pass

    params = block.separation
    side = reader.trackside_velocity(column, lo, hi)
    centre_k = block.start.shape[1] // 2
    out = {"sleeper": block.first_sleeper + row, "trackside_column": int(column),
           "correlation": math.nan, "rms_vibration_centre": math.nan,
           "rms_trackside_velocity": math.nan, "correlation_weighted": math.nan}
    corr, weights = [], []
    for k, sep in used:
        a, b = block.start[row, k] - lo, block.stop[row, k] - lo
        piece = side[a:b]
        if not np.all(np.isfinite(piece)):
            continue
        filtered = band_pass(piece, block.fs_hz, params.f_low_hz, params.f_high_hz,
                             params.filter_order)
        c = nan_pearson_correlation(sep.vibration, filtered)
        if not math.isfinite(c):
            continue
        corr.append(c)
        weights.append(block.weights[row, k])
        if k == centre_k:
            out.update(correlation=c, rms_vibration_centre=nan_rms(sep.vibration),
                       rms_trackside_velocity=nan_rms(filtered))
    w = np.asarray(weights, float)
    if w.sum() > 0:
        out["correlation_weighted"] = float(np.dot(w, corr) / w.sum())
    return out


def separate_segment(block: SleeperBlock, row: int, k: int) -> tuple[Any, np.ndarray]:
    """The separation of one segment, read and corrected as in :func:`process_block`.

    Returns ``(Separation, times_s)`` (LDV clock) for figures such as Fig. 10.
    """
    from railldv.separation import separate

    lo, hi = int(block.start[row, k]), int(block.stop[row, k])
    with one_thread(), RecordingReader(
            block.path, body_highpass_hz=block.body_highpass_hz if block.body_correction
            else None) as reader:
        x, _ = reader.ldv_span(lo, hi, body_correction=block.body_correction)
        times = reader.ldv_times(lo, hi)
    return separate(x, block.fs_hz, block.separation), times
