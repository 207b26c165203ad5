"""Recording pipeline: per-sleeper processing throughput on a synthetic field recording.

The input is a 580-sleeper field-like recording (the number of Fig. 9c-d /
Fig. 11c; 5-30 km/h, 100 kHz, body accelerometers; built by
:func:`railldv.synthetic.simple.simple_field_recording`, 120 sleepers
with ``--quick``) written to a temporary file. Rows, all on one core (serial,
one BLAS thread):

- the pipeline with the default adaptive weighting (the width follows each
  centre's position uncertainty; segments under 1 % of the peak weight are not cut),
  with the paper's fixed Gaussian (9 segments per sleeper) and with the centre-only
  cut: sleepers/s, LDV samples/s, the real-time factor (recording seconds per
  processing second; goal: >= 20x with the default weighting) and the time per 60 s
  of recording;
- the separation alone on the paper's segments (batch calls), to show how much of
  the time is the separation itself;
- ``railldv process`` end to end, what a user runs: the CLI's work in-process
  (:func:`railldv.workflows.process_recordings`: the pipeline, the passage and spectral
  features, the figures, the report, the files and the DuckDB rows), best of
  :data:`E2E_REPEAT`, beside the pipeline alone; its CPU time counts every thread of
  the process (DuckDB's too), the real-time factor is what the user gets;
- camera-free detection (:func:`railldv.processing.passages.find_passages`):
  the pipeline with the default camera-free check beside the pipeline without
  it (goal: detection adds < 10 %), and the camera-free pipeline (sleepers
  from the LDV signal) beside the camera pipeline, best of :data:`CHECK_REPEAT`
  interleaved runs each. The difference of the two pipeline times is a difference of two
  4-5 s timings, too noisy on a shared machine for a 10 % goal, so the check's cost is
  also timed directly, as the preparation of the recording (centres, the detection,
  the fusion, the plan) with the check less without it (the row gives the difference in
  the LDV samples the two plans cut), and the detection alone, best of
  :data:`CHECK_REPEAT`;
- baseline: the straightforward implementation timed on a subset of the
  sleepers: the whole LDV and body channels read into memory, the body
  velocity integrated by one FFT over the whole record, every segment
  separated by its own call, the x1 spectrum by a zero-padded FFT at 1 Hz
  resolution.

Every time is the CPU time of this thread (:func:`railldv.bench.best_wall_and_cpu`),
the best of :data:`REPEAT` runs (one for the paper's weighting, the slow baseline): on a
shared machine wall time also counts the time other processes held the core.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from railldv.bench import BenchRow, best_wall_and_cpu
from railldv.config import PROCESS_PRESET, load_config
from railldv.metrics import nan_rms

BASELINE_SLEEPERS = 60
#: Runs of each timed pipeline (best CPU time kept); the paper's weighting runs once.
REPEAT = 3
#: Interleaved runs of the pipeline with and without the camera-free check, and of the
#: detection alone: the check's share is a difference of two timings, so more runs.
CHECK_REPEAT = 5
#: Runs of ``railldv process`` end to end (about 2.5 pipelines each).
E2E_REPEAT = 3


def _cpu_s(fn, repeat: int = REPEAT) -> float:
    return best_wall_and_cpu(fn, repeat=repeat, min_total_s=0.0)[1]


def _recording(folder: Path, n_sleepers: int) -> Path:
    from railldv.io import write_recording
    from railldv.speckle.surface import SurfaceScattering
    from railldv.synthetic.simple import SimpleFieldSpec, simple_field_recording

    spec = SimpleFieldSpec(n_sleepers=n_sleepers, recording_id=f"bench-{n_sleepers}",
                           scattering=SurfaceScattering())
    return write_recording(folder / "bench.h5", simple_field_recording(spec))


def _baseline(path: Path, cfg, prep, sleepers: range) -> None:
    import h5py

    from railldv.processing.integrate import integrate_acceleration
    from railldv.separation import separate

    with h5py.File(path, "r") as f:
        ldv = f["ldv/velocity"][:].astype(float)
        body = f["ldv/body_acceleration"][:].mean(axis=1)
    fs = prep.recording.ldv_velocity.fs_hz
    ldv = ldv - integrate_acceleration(body, fs, prep.body_highpass_hz)
    plan = prep.plan
    for i in sleepers:
        spectra = []
        for k in np.flatnonzero(plan.valid[i]):
            sep = separate(ldv[plan.start[i, k]:plan.stop[i, k]], fs, cfg.separation)
            nan_rms(sep.vibration)
            nan_rms(sep.noise)
            x1 = sep.imputed - sep.imputed.mean()
            spectra.append(np.abs(np.fft.rfft(x1 * np.hanning(x1.size), int(fs))))
        np.average(np.array(spectra) ** 2, axis=0, weights=plan.weights[i, plan.valid[i]])


def _separation_only(path: Path, cfg, prep) -> None:
    from railldv.processing.blocks import RecordingReader
    from railldv.separation import separate_batch

    plan = prep.plan
    with RecordingReader(path) as reader:
        for i in range(plan.n_sleepers):
            ks = np.flatnonzero(plan.valid[i])
            lo, hi = int(plan.start[i, ks].min()), int(plan.stop[i, ks].max())
            x, _ = reader.ldv_span(lo, hi, body_correction=False)
            separate_batch([x[plan.start[i, k] - lo: plan.stop[i, k] - lo] for k in ks],
                           plan.fs_hz, cfg.separation)


def run(quick: bool = False) -> list[BenchRow]:
    from railldv.parallel import Execution
    from railldv.processing.options import resolve_options
    from railldv.processing.pipeline import prepare_recording, process_recording

    cfg = load_config(PROCESS_PRESET)
    n_sleepers = 120 if quick else 580
    rows: list[BenchRow] = []
    with tempfile.TemporaryDirectory(prefix="railldv-bench-") as tmp:
        start = time.perf_counter()
        path = _recording(Path(tmp), n_sleepers)
        build_s = time.perf_counter() - start
        serial = Execution(workers=1)
        prep = prepare_recording(path, cfg, resolve_options(None, weighting="paper"))
        adaptive_plan = prepare_recording(path, cfg, resolve_options(None)).plan
        ldv = prep.recording.ldv_velocity
        duration_s, n_samples = ldv.duration_s, ldv.n_samples
        process_recording(path, cfg, execution=serial, options={"block_sleepers": 1})  # warm
        results = {}
        for weighting in ("adaptive", "paper", "centre"):
            results[weighting] = _cpu_s(lambda w=weighting: process_recording(
                path, cfg, execution=serial, weighting=w), 1 if weighting == "paper" else REPEAT)
        sep_s = _cpu_s(lambda: _separation_only(path, cfg, prep), 1)
        passages = _check_times(path, cfg, serial)
        detect_s = _cpu_s(lambda: _detect(path), CHECK_REPEAT)
        end_to_end_s = _end_to_end_s(path, cfg, serial, Path(tmp))
        subset = range(n_sleepers // 2 - BASELINE_SLEEPERS // 2,
                       n_sleepers // 2 + BASELINE_SLEEPERS // 2)
        base_s = _cpu_s(lambda: _baseline(path, cfg, prep, subset), 1)
    speeds = prep.speeds_m_s * 3.6
    common = (f"{n_sleepers} sleepers, {speeds.min():.0f}-{speeds.max():.0f} km/h, "
              f"{duration_s:.1f} s at {ldv.fs_hz / 1e3:g} kHz")
    base_rate = len(subset) / base_s
    labels = {"adaptive": "adaptive weighting (default)", "paper": "paper's Gaussian, 9 segments",
              "centre": "centre segment only"}
    for weighting, seconds in results.items():
        per_60 = 60.0 * seconds / duration_s
        realtime = duration_s / seconds
        goal = " (goal >= 20x real time)" if weighting == "adaptive" else ""
        extra_note = (f"; {adaptive_plan.n_valid.mean():.2f} segments per sleeper, "
                      f"{duration_s / results['paper']:.1f}x real time for the "
                      "paper's weighting" if weighting == "adaptive" else "")
        rows.append(BenchRow(
            suite="recordings", name=f"pipeline, {labels[weighting]}",
            throughput=n_sleepers / seconds, unit="sleepers/s",
            baseline=(n_sleepers / results["paper"] if weighting == "adaptive" else
                      base_rate if weighting == "paper" else None),
            baseline_name=("pipeline with the paper's weighting" if weighting == "adaptive"
                           else f"whole-channel, per-segment calls ({len(subset)} sleepers)"),
            seconds=seconds,
            notes=f"{common}; {realtime:.1f}x real time (CPU time){goal}; "
                  f"{n_samples / seconds / 1e6:.2f} M LDV samples/s; "
                  f"60 s of recording in {per_60:.1f} s{extra_note}",
            extra={"ldv_samples_per_s": n_samples / seconds, "seconds_per_60s": per_60,
                   "realtime_factor": realtime, "recording_s": duration_s,
                   "build_s": build_s}))
    rows.append(BenchRow(
        suite="recordings", name="separation alone, paper's segments",
        throughput=n_sleepers / sep_s, unit="sleepers/s", seconds=sep_s,
        notes=f"{100 * sep_s / results['paper']:.0f} % of the paper-weighting pipeline time; "
              f"60 s of recording in {60 * sep_s / duration_s:.1f} s",
        extra={"seconds_per_60s": 60 * sep_s / duration_s}))
    rows.append(_end_to_end_row(n_sleepers, duration_s, end_to_end_s, results["adaptive"]))
    rows += _passage_rows(n_sleepers, n_samples, passages, detect_s)
    return rows


def _end_to_end_s(path: Path, cfg, serial, folder: Path) -> float:
    """Best CPU time of the process (all threads) of ``railldv process``'s work in-process,
    into a new output folder each run (a rerun into the same one would be skipped)."""
    from railldv.workflows import process_recordings

    best = float("inf")
    for run in range(E2E_REPEAT):
        out = folder / f"process-{run}"
        start = time.process_time()
        outcomes = process_recordings([path], cfg, out_dir=out, execution=serial)
        best = min(best, time.process_time() - start)
        # a batch records a failed file and goes on: a failure must not be timed as a run
        failed = [o for o in outcomes if o.status != "processed"]
        if failed:
            raise RuntimeError(f"end-to-end bench run {run}: {failed[0].path.name} "
                               f"{failed[0].status}: {failed[0].message}")
    return best


def _end_to_end_row(n_sleepers: int, duration_s: float, seconds: float,
                    pipeline_s: float) -> BenchRow:
    return BenchRow(
        suite="recordings", name="railldv process end to end (default)",
        throughput=n_sleepers / seconds, unit="sleepers/s",
        baseline=n_sleepers / pipeline_s, baseline_name="the pipeline alone (adaptive)",
        seconds=seconds,
        notes=f"{duration_s / seconds:.1f}x real time (CPU time of the process); "
              f"{seconds - pipeline_s:.1f} s beyond the pipeline's thread time (passage "
              f"features, figures, report, files, database, and any other thread's CPU); "
              f"60 s of recording in {60 * seconds / duration_s:.1f} s",
        extra={"realtime_factor": duration_s / seconds, "seconds_per_60s":
               60 * seconds / duration_s, "beyond_pipeline_s": seconds - pipeline_s})


def _check_times(path: Path, cfg, serial) -> dict[str, float]:
    """Best CPU time of :data:`CHECK_REPEAT` interleaved runs each: the pipeline without the
    check, with it, camera-free, and the preparation (centres, fusion, plan) without and
    with it [s]; ``samples_ratio``: the LDV samples the plan cuts with the check over those
    without it (near 1: the separation's work is the same, and the preparations'
    difference is the check's whole cost)."""
    from railldv.processing.options import resolve_options
    from railldv.processing.pipeline import prepare_recording, process_recording

    runs: dict[str, list[float]] = {name: [] for name in (
        "no check", "check", "camera-free", "prepare", "prepare with check")}
    cut = {}
    for _ in range(CHECK_REPEAT):  # interleaved: a burst of machine load hits all alike
        for name, opts in (("no check", {"passage_check": False}), ("check", {}),
                           ("camera-free", {"sleeper_source": "ldv"})):
            start = time.thread_time()
            process_recording(path, cfg, execution=serial, options=opts)
            runs[name].append(time.thread_time() - start)
        for name, opts in (("prepare", {"passage_check": False}), ("prepare with check", {})):
            start = time.thread_time()
            plan = prepare_recording(path, cfg, resolve_options(opts)).plan
            runs[name].append(time.thread_time() - start)
            cut[name] = int(((plan.stop - plan.start) * plan.valid).sum())
    best = {name: min(times) for name, times in runs.items()}
    return {**best, "samples_ratio": cut["prepare with check"] / cut["prepare"]}


def _detect(path: Path) -> None:
    from railldv.io import read_recording
    from railldv.processing.passages import find_passages

    rec = read_recording(path, lazy=True)
    find_passages(rec.ldv_velocity, rec.track.sleeper_spacing_m, rec.track.sleeper_width_m,
                  signal_level=rec.signal_level)


def _passage_rows(n_sleepers: int, n_samples: int, passages: dict[str, float],
                  detect_s: float) -> list[BenchRow]:
    plain, with_check_s = passages["no check"], passages["check"]
    added = 100 * (with_check_s - plain) / plain
    direct_s = passages["prepare with check"] - passages["prepare"]
    more = 100 * (passages["samples_ratio"] - 1)
    work = ("the separation's work is the same" if abs(more) < 0.1 else
            "the separation's work differs, which this leaves out")
    return [
        BenchRow(suite="recordings", name="pipeline with the camera-free check (default)",
                 throughput=n_sleepers / with_check_s, unit="sleepers/s",
                 baseline=n_sleepers / plain, baseline_name="pipeline without the check",
                 seconds=with_check_s,
                 notes=f"the check costs {direct_s:.2f} s = {100 * direct_s / plain:.1f} % "
                       f"of the pipeline (goal < 10 %; preparing the recording with it "
                       f"less without it; its plan cuts {more:+.3f} % LDV samples: {work}); "
                       f"the two pipeline times differ by "
                       f"{added:.1f} % (best of {CHECK_REPEAT} interleaved; a difference of "
                       f"two {plain:.1f} s times on a shared machine); detection alone "
                       f"{detect_s:.2f} s = {100 * detect_s / plain:.1f} %, "
                       f"{n_samples / detect_s / 1e6:.1f} M LDV samples/s",
                 extra={"without_check_s": plain, "detect_s": detect_s,
                        "detect_share_percent": 100 * detect_s / plain,
                        "check_s": direct_s, "check_share_percent": 100 * direct_s / plain,
                        "pipeline_difference_percent": added}),
        BenchRow(suite="recordings", name="pipeline, camera-free (sleepers from the LDV)",
                 throughput=n_sleepers / passages["camera-free"], unit="sleepers/s",
                 baseline=n_sleepers / plain, baseline_name="camera pipeline without the check",
                 seconds=passages["camera-free"],
                 notes="the track continues past the camera's sleepers, so the LDV finds a "
                       "few more at both ends"),
    ]
