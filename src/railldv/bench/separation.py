"""Bench: every separation method (the default, the paper's, the default without its
Wiener filter and with its optional floor subtraction, the simple baselines)
beside a straightforward statsmodels + PyWavelets + SciPy implementation of the
paper's three steps.

Both run on the same synthetic sleeper-like segments (damped 260 Hz / 720 Hz /
1.4 kHz modes of about 1 mm/s plus sparse heavy-tailed spikes and Student-t
background at 100 kHz), one core, and both are scored by their correlation
with the known vibration and noise, so speed is compared at visible accuracy.
The baseline is timed once per segment (it takes seconds to minutes); each method
is the best of nine or more passes over the segments after a warm-up call, the
methods' passes taken in turn (:func:`~railldv.bench.best_wall_and_cpu_interleaved`),
in wall time (the rows' throughput) and in CPU time of the thread (the notes and
``extra``: steadier on a shared machine, as it leaves out the time other processes
held the core).
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from railldv.bench import BenchRow, best_wall_and_cpu_interleaved
from railldv.metrics import pearson_correlation
from railldv.rng import generator

FS_HZ = 100e3
BASELINE_NAME = "statsmodels+PyWavelets+SciPy"


def sleeper_like_segment(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(vibration, noise) [m/s] of a synthetic LDV segment (see the module docstring)."""
    rng = generator(seed, "bench-separation", n)
    t = np.arange(n) / FS_HZ
    dur = n / FS_HZ
    vib = np.zeros(n)
    for f_hz, zeta, amp in ((260.0, 0.06, 1.0), (720.0, 0.04, 0.6), (1400.0, 0.03, 0.35)):
        w = 2 * np.pi * f_hz
        for _ in range(max(2, round(dur / 2e-3))):
            tau = t - rng.uniform(-0.2, 1.0) * dur
            env = np.where(tau >= 0, np.exp(-zeta * w * np.clip(tau, 0, None)), 0.0)
            vib += amp * rng.uniform(0.5, 1.0) * env * np.sin(w * tau + rng.uniform(0, 2 * np.pi))
    idx = np.arange(n)
    noise = 0.15e-3 * rng.standard_t(3, n)
    for centre in rng.uniform(0, n, rng.poisson(1.5 * dur * 1e3)):
        width = rng.uniform(0.3, 2.0)
        amp = rng.choice([-1.0, 1.0]) * np.exp(rng.normal(np.log(3e-3), 0.7))
        noise += amp * np.exp(-0.5 * ((idx - centre) / width) ** 2)
    return vib * 1e-3, noise


def reference_separation(x: np.ndarray, fs_hz: float, p=None) -> tuple[np.ndarray, np.ndarray]:
    """Steps 1-3 written plainly with PyWavelets, statsmodels (exact MLE) and SciPy.

    Returns (vibration, noise).
    """
    import pywt
    from scipy import signal
    from statsmodels.tsa.arima.model import ARIMA

    from railldv.config import SeparationParams

    p = p or SeparationParams()
    n = x.shape[0]
    _, detail = pywt.dwt(x, "haar")
    indicator = np.abs(pywt.idwt(None, detail, "haar"))[:n]
    k = int(np.floor(p.spike_percent * n / 100 + 0.5))
    labelled = np.zeros(n, dtype=bool)
    labelled[np.argsort(-indicator, kind="stable")[:k]] = True
    predictions = []
    for series, mask in ((x, labelled), (x[::-1].copy(), labelled[::-1])):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit = ARIMA(series, order=(p.ar_order, p.diff_order, p.ma_order)).fit()
            predictions.append(np.asarray(fit.apply(np.where(mask, np.nan, series)).predict()))
    x1 = np.where(labelled, 0.5 * (predictions[0] + predictions[1][::-1]), x)
    if p.f_low_hz > 0:
        band = signal.butter(p.filter_order, [p.f_low_hz, p.f_high_hz], "bandpass", fs=fs_hz,
                             output="sos")
    else:
        band = signal.butter(p.filter_order, p.f_high_hz, "lowpass", fs=fs_hz, output="sos")
    high = signal.butter(p.filter_order, p.f_high_hz, "highpass", fs=fs_hz, output="sos")
    vibration = signal.sosfiltfilt(band, x1)
    return vibration, (x - x1) + signal.sosfiltfilt(high, x1)


def _methods() -> dict:
    """Every method, by name, as a ``separate``-like callable (the default first)."""
    from functools import partial

    from railldv.config import SeparationParams
    from railldv.separation import METHODS, baselines

    default = METHODS["default"]
    return {
        "default (robust)": default,
        "paper": METHODS["paper"],
        # the robust method without its Wiener filter, and with the optional floor
        # subtraction (docs/separation.md)
        "default without the Wiener filter": partial(
            default, params=SeparationParams(robust_wiener_passes=0)),
        "default + floor subtraction (opt-in, alpha 0.5)": partial(
            default, params=SeparationParams(robust_floor_subtraction=0.5)),
        "direct": baselines.direct,
        "median-9": partial(baselines.median_filter, kernel_size=9),
        "median-25": partial(baselines.median_filter, kernel_size=25),
        "hampel-3": partial(baselines.hampel_filter, half_window=3),
        "wavelet": baselines.wavelet_denoise,
    }


def _scores(estimates, segments) -> tuple[float, float]:
    vib = float(np.mean([pearson_correlation(v, segments[i][0])
                         for i, (v, _) in enumerate(estimates)]))
    noise = float(np.mean([pearson_correlation(e, segments[i][1])
                           for i, (_, e) in enumerate(estimates)]))
    return vib, noise


def _case(n: int, n_segments: int, n_baseline: int) -> list[BenchRow]:
    """One row per method on the same segments, each beside the statsmodels reference
    (the paper's Steps 1-3 written plainly) timed in the same run; then its own row."""
    segments = [sleeper_like_segment(n, seed) for seed in range(n_segments)]
    signals = [v + e for v, e in segments]
    baseline = None
    ref_notes = "not timed (--quick)"
    ref_extra: dict[str, float] = {}
    baseline_cpu = None
    if n_baseline:
        elapsed, cpu, estimates = [], [], []
        for i in range(n_baseline):
            t0, c0 = time.perf_counter(), time.thread_time()
            estimates.append(reference_separation(signals[i], FS_HZ))
            elapsed.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
        baseline = n / float(np.mean(elapsed))
        baseline_cpu = n / float(np.mean(cpu))
        vib_c, noise_c = _scores(estimates, segments)
        ref_extra = {"baseline_s": float(np.mean(elapsed)), "baseline_cpu_s": float(np.mean(cpu)),
                     "baseline_vibration_corr": vib_c, "baseline_noise_corr": noise_c}
        ref_notes = f"{vib_c:.3f}/{noise_c:.3f} (on {n_baseline} segment(s))"
    rows = []
    methods, warm = _methods(), {}
    for name, fn in methods.items():
        start = time.perf_counter()
        fn(signals[0], FS_HZ)  # warm-up (numba cache load or compilation)
        warm[name] = time.perf_counter() - start
    timings = best_wall_and_cpu_interleaved(
        {name: (lambda fn=fn: [fn(x, FS_HZ) for x in signals]) for name, fn in methods.items()})
    for name, fn in methods.items():
        (wall, cpu), warm_s = timings[name], warm[name]
        seconds, cpu_rate = wall / n_segments, n * n_segments / cpu
        results = [fn(x, FS_HZ) for x in signals]
        vib_c, noise_c = _scores([(r.vibration, r.noise) for r in results], segments)
        cpu_extra = {"cpu_throughput": cpu_rate}
        cpu_notes = f"CPU time: {cpu_rate / 1e6:.3g} M samples/s"
        if baseline_cpu:
            cpu_extra["cpu_ratio"] = cpu_rate / baseline_cpu
            cpu_notes += f", {cpu_rate / baseline_cpu:.0f}x"
        rows.append(BenchRow(
            suite="separation", name=f"{name}, {n} samples", throughput=n / seconds,
            unit="samples/s", baseline=baseline, baseline_name=BASELINE_NAME, seconds=seconds,
            notes=f"corr vib/noise {vib_c:.3f}/{noise_c:.3f} on {n_segments} segments; "
                  f"{cpu_notes}; statsmodels {ref_notes}",
            extra={"vibration_corr": vib_c, "noise_corr": noise_c, "first_call_s": warm_s,
                   **cpu_extra, **ref_extra}))
    if baseline is not None:
        rows.append(BenchRow(
            suite="separation", name=f"{BASELINE_NAME} (the paper's Steps 1-3), {n} samples",
            throughput=baseline, unit="samples/s", seconds=ref_extra["baseline_s"],
            notes=f"corr vib/noise {ref_notes}", extra=ref_extra))
    return rows


def run(quick: bool = False) -> list[BenchRow]:
    """Rows for 720- and 7 200-sample segments (20 and 2 km/h on the V-Track sleepers)."""
    return [
        *_case(720, n_segments=20 if quick else 50, n_baseline=1 if quick else 2),
        *_case(7200, n_segments=3 if quick else 10, n_baseline=0 if quick else 1),
    ]
