"""SNR error against the sleeper-surface truth: adaptive, paper and centre-only weightings.

For each source (``field``: :mod:`railldv.synthetic.field`, from the track-dynamics and
speckle simulators; ``simple``: :mod:`railldv.synthetic.simple`, an independent generator)
and seed, the signal is built once; for each camera jitter the clocks are drawn again
(sleeper detection jitter J, reference objects jitter J in both clocks) and the
recording is processed with each weighting. The error of a sleeper is the estimated SNR
minus ``/truth/snr_db_surface`` (Eq. 13 over the samples where the spot is on it),
and minus ``/truth/snr_db_surface_band`` (the same with the true vibration band-passed
to the separation's [f_L, f_H], the part of the motion the method calls vibration).

Seeds 1-2 choose ``uncertainty_factor`` (``--tune``; ``window_margin_factor`` was chosen
on them with ``tools/eval_windows.py``, ``--margin-factor`` sets it); seeds 11-13 are held
out and are the only ones reported. Everything is cached under ``--cache`` (JSON per processed run).

    PYTHONPATH=src python tools/eval_weighting.py --cache /tmp/i15-eval [--tune]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from railldv.config import load_config
from railldv.io import read_recording, write_recording
from railldv.processing.pipeline import process_recording
from railldv.rng import generator
from railldv.synthetic.parts import camera_clock, passage, reference_positions_m

JITTERS_MS = (0.5, 1.0, 2.0, 4.0)
TRAIN_SEEDS = (1, 2)
HELD_OUT_SEEDS = (11, 12, 13)
N_SLEEPERS = 120
SPEEDS_KMH = (5.0, 30.0)
WEIGHTINGS = ("adaptive", "adaptive-camera", "paper", "centre")
SPEED_BINS_KMH = ((5.0, 10.0), (10.0, 20.0), (20.0, 30.01))
FACTORS = (0.5, 1.0, 2.0, 3.0)


def _source_name(source: str, noise_scale: float) -> str:
    """``field`` at the simulators' speckle level, ``field-n0.25`` at a quarter of it."""
    return source if noise_scale == 1 else f"{source}-n{noise_scale:g}"


def _base(cache: Path, source: str, seed: int, noise_scale: float = 1.0) -> Path:
    path = cache / f"{_source_name(source, noise_scale)}-{seed}-base.h5"
    if path.exists():
        return path
    cfg = load_config("ballasted")
    if source == "field":
        from railldv.synthetic.field import SynthSpec, synthetic_recording

        rec = synthetic_recording(cfg, SynthSpec(
            n_sleepers=N_SLEEPERS, speed_min_kmh=SPEEDS_KMH[0], speed_max_kmh=SPEEDS_KMH[1],
            seed=seed, recording_id=f"{source}-{seed}", noise_scale=noise_scale))
    elif noise_scale != 1:
        raise SystemExit("--noise-scales applies to the field source only")
    else:
        from railldv.synthetic.simple import SimpleFieldSpec, simple_field_recording

        rec = simple_field_recording(SimpleFieldSpec(
            n_sleepers=N_SLEEPERS, speed_min_kmh=SPEEDS_KMH[0], speed_max_kmh=SPEEDS_KMH[1],
            seed=seed, recording_id=f"{source}-{seed}"), cfg)
    return write_recording(path, rec)


def _with_jitter(cache: Path, base: Path, source: str, seed: int, jitter_ms: float) -> Path:
    path = cache / f"{source}-{seed}-j{jitter_ms:g}.h5"
    if path.exists():
        return path
    rec = read_recording(base, lazy=False)
    d_s = rec.track.sleeper_spacing_m
    run = passage(*SPEEDS_KMH, N_SLEEPERS, d_s)
    n_refs = len(rec.ldv_reference_times_s)
    refs = run.time_at(reference_positions_m(N_SLEEPERS, d_s, n_refs))
    centre_t = np.asarray(rec.truth["ldv_sleeper_times_s"])
    j = jitter_ms * 1e-3
    clock = camera_clock(generator(seed, "eval-weighting", str(jitter_ms)), centre_t, refs,
                         offset_s=float(rec.truth_attrs["clock_offset_s"]),
                         drift=float(rec.truth_attrs["clock_drift"]), camera_jitter_s=j,
                         reference_jitter_s=j)
    out = dataclasses.replace(rec, camera_sleeper_times_s=clock.sleeper_times_s,
                              camera_reference_times_s=clock.camera_reference_times_s,
                              ldv_reference_times_s=clock.ldv_reference_times_s,
                              truth_attrs={**rec.truth_attrs, "camera_jitter_s": j,
                                           "reference_jitter_s": j})
    return write_recording(path, out)


def _run(cache: Path, path: Path, weighting: str, factor: float, margin: float) -> dict:
    key = cache / f"{path.stem}-{weighting}-{factor:g}-m{margin:g}.json"
    if key.exists():
        return json.loads(key.read_text())
    # adaptive-camera: the adaptive weighting on the camera centres alone (no fusion)
    result = process_recording(path, "ballasted", options={
        "weighting": weighting.removesuffix("-camera"), "uncertainty_factor": factor,
        "window_margin_factor": margin, "fuse_passages": weighting == "adaptive"})
    rec = read_recording(path, lazy=False)
    frame = result.sleepers
    out = {"snr_db": frame["snr_db"].tolist(),
           "time_s": frame["time_s"].tolist(),
           "truth_time_s": np.asarray(rec.truth["ldv_sleeper_times_s"]).tolist(),
           "true_speed_kmh": _true_speeds_kmh(rec).tolist(),
           "truth": np.asarray(rec.truth["snr_db_surface"]).tolist(),
           "truth_band": np.asarray(rec.truth["snr_db_surface_band"]).tolist(),
           "weight_width_m": frame["weight_width_m"].tolist(),
           "position_uncertainty_m": frame["position_uncertainty_m"].tolist(),
           "n_segments": frame["n_segments"].tolist(),
           "speed_kmh": frame["speed_kmh"].tolist(),
           "camera_jitter_s": result.summary.camera_jitter_s}
    key.write_text(json.dumps(out))
    return out


def _true_speeds_kmh(rec) -> np.ndarray:
    """The true speed at each sleeper centre (d_s over the true centre times) [km/h]."""
    t = np.asarray(rec.truth["ldv_sleeper_times_s"], float)
    return 3.6 * np.gradient(np.arange(t.size) * rec.track.sleeper_spacing_m, t)


def _stats(runs: list[dict], key: str, speed_bin: tuple[float, float] | None = None
           ) -> tuple[float, float, float]:
    """(median |error| dB, median signed error dB, lowest Spearman rho over the runs),
    over the sleepers whose true speed is in ``speed_bin`` [km/h] (all: None)."""
    err, rho = [], []
    for r in runs:
        est, truth = np.asarray(r["snr_db"]), np.asarray(r[key])
        ok = np.isfinite(est) & np.isfinite(truth)
        if speed_bin is not None:
            v = np.asarray(r["true_speed_kmh"])
            ok &= (v >= speed_bin[0]) & (v < speed_bin[1])
        err.append(est[ok] - truth[ok])
        rho.append(spearmanr(est[ok], truth[ok]).statistic)
    e = np.concatenate(err)
    return float(np.median(np.abs(e))), float(np.median(e)), float(min(rho))


def _centre_error_mm(runs: list[dict], speed_bin: tuple[float, float] | None = None) -> float:
    """Median |centre used - true centre| along the track [mm] (speed-binned as _stats)."""
    err = []
    for r in runs:
        v = np.asarray(r["true_speed_kmh"])
        e = np.abs(np.asarray(r["time_s"]) - np.asarray(r["truth_time_s"])) * v / 3.6
        if speed_bin is not None:
            e = e[(v >= speed_bin[0]) & (v < speed_bin[1])]
        err.append(e)
    return float(np.median(np.concatenate(err)) * 1e3)


def _print_bins(name: str, weighting: str, jitter: float, runs: list[dict]) -> list[tuple]:
    rows = []
    for speed_bin in SPEED_BINS_KMH:
        med_b, bias_b, rho_b = _stats(runs, "truth_band", speed_bin)
        centre_mm = _centre_error_mm(runs, speed_bin)
        rows.append((name, weighting, jitter, speed_bin, med_b, bias_b, rho_b, centre_mm))
        print(f"    {speed_bin[0]:g}-{speed_bin[1]:g} km/h: in band median|err| {med_b:5.2f} dB "
              f"bias {bias_b:+5.2f} dB rho_min {rho_b:.3f} | centre error {centre_mm:5.2f} mm",
              flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--cache", type=Path, default=Path("/tmp/railldv-eval-weighting"))
    parser.add_argument("--tune", action="store_true", help="training seeds: choose the factor")
    parser.add_argument("--factor", type=float, default=1.0)
    parser.add_argument("--margin-factor", type=float, default=1.0,
                        help="adaptive: window margin / position uncertainty")
    parser.add_argument("--sources", default="field,simple")
    parser.add_argument("--weightings", default=",".join(WEIGHTINGS))
    parser.add_argument("--jitters", default=",".join(f"{j:g}" for j in JITTERS_MS),
                        help="camera jitter [ms], comma-separated")
    parser.add_argument("--noise-scales", default="1",
                        help="field: speckle noise times these (SynthSpec.noise_scale)")
    args = parser.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    seeds = TRAIN_SEEDS if args.tune else HELD_OUT_SEEDS
    jitters = tuple(float(j) for j in args.jitters.split(","))
    rows, binned = [], []
    for source, scale in [(s, float(k)) for s in args.sources.split(",")
                          for k in args.noise_scales.split(",")]:
        paths = {}
        for seed in seeds:
            base = _base(args.cache, source, seed, scale)
            for jitter in jitters:
                paths[seed, jitter] = _with_jitter(args.cache, base, _source_name(source, scale),
                                                   seed, jitter)
        cases = ([("adaptive", f) for f in FACTORS] if args.tune else
                 [(w, args.factor) for w in args.weightings.split(",")])
        for weighting, factor in cases:
            for jitter in jitters:
                runs = [_run(args.cache, paths[s, jitter], weighting, factor,
                             args.margin_factor) for s in seeds]
                med, bias, rho = _stats(runs, "truth")
                med_b, bias_b, rho_b = _stats(runs, "truth_band")
                width = np.nanmedian(np.concatenate([r["weight_width_m"] for r in runs]))
                nseg = np.mean(np.concatenate([r["n_segments"] for r in runs]))
                jit = np.mean([r["camera_jitter_s"] for r in runs])
                name = _source_name(source, scale)
                rows.append((name, weighting, factor, jitter, med, bias, rho, med_b, bias_b,
                             rho_b, width, nseg, jit))
                print(f"{name:6s} {weighting:8s} c={factor:<4g} J={jitter:<4g} ms  "
                      f"full band: median|err| {med:5.2f} dB bias {bias:+5.2f} dB rho_min "
                      f"{rho:.3f} | in band: median|err| {med_b:5.2f} dB bias {bias_b:+5.2f} "
                      f"dB rho_min {rho_b:.3f} | "
                      f"width {width * 1e3:5.1f} mm  segments {nseg:4.2f}  "
                      f"jitter est {jit * 1e3:.2f} ms | centre error "
                      f"{_centre_error_mm(runs):5.2f} mm", flush=True)
                binned.extend(_print_bins(name, weighting, jitter, runs))
    name = "tune" if args.tune else (f"held-out-{args.sources}-{args.weightings}"
                                      f"-n{args.noise_scales}-j{args.jitters}")
    (args.cache / f"{name}.json").write_text(json.dumps({"rows": rows, "by_speed": binned}))
    if not math.isfinite(rows[0][4]):
        raise SystemExit("no result")


if __name__ == "__main__":
    main()
