"""What the SNR error on ``railldv.synthetic.field`` is made of, per sleeper (issue 15).

On a field recording written with ``truth_series`` (the true vibration v and noise n sample
by sample), each sleeper's centre segment is cut at its TRUE centre and speed (d / v), read
and body-corrected as the pipeline reads it, and separated. With mean squares P over the
segment, x2 the separated vibration, xi the separated noise and v_b the true vibration
band-passed to [f_L, f_H] by the same filter (Step 3), the error of Eq. 13 against the
surface truth splits exactly into

    10 lg(P_x2 / P_xi) - SNR_surface =   10 lg(P_vb / P_v)      (a) definition: motion
                                                                  outside [f_L, f_H]
                                       + 10 lg(P_x2 / P_vb)     (b) speckle left in x2
                                       + 10 lg(P_n / P_xi)      (c) noise estimate
                                       + [10 lg(P_v / P_n) - SNR_surface]  (d) window

and the pipeline's own estimate (weighting, clock sync and speeds at camera jitter J) minus
the true-centre one is (e) alignment. Against the in-band truth (a) drops out. ``oracle``
subtracts the exact in-band noise power, P_x2 - P_leak with leak = x2 - v_b: what any
estimator that removes the noise power left in x2 could at best reach; ``flat correction``
subtracts x1's power density in [f_H, 2 f_H] taken flat over [f_L, f_H].

Speckle levels: the recording's noise times k (``--noise-scales``), x + (k - 1) n, which is
``SynthSpec.noise_scale = k`` (tests/processing/test_snr_levels.py). Seeds 1-2 are the
development seeds (the analysis, not a tuning, but they are not reported as held out).

    PYTHONPATH=src python tools/decompose_snr.py --cache /tmp/snr-decompose --seeds 1,2
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import h5py
import numpy as np

from railldv.config import load_config
from railldv.io import write_recording
from railldv.processing.blocks import RecordingReader
from railldv.processing.segmentation import plan_centre_segments
from railldv.separation import separate
from railldv.separation.filters import band_pass, split_bands
from railldv.units import KMH_PER_MS

sys.path.insert(0, str(Path(__file__).parent))
import eval_weighting as ev  # the held-out evaluation's recordings and runs

PARTS = ("a_definition", "b_speckle_in_x2", "c_noise_estimate", "d_window")


def _recording(cache: Path, seed: int) -> Path:
    path = cache / f"field-{seed}-series.h5"
    if path.exists():
        return path
    from railldv.synthetic.field import SynthSpec, synthetic_recording

    rec = synthetic_recording(load_config("ballasted"), SynthSpec(
        n_sleepers=ev.N_SLEEPERS, speed_min_kmh=ev.SPEEDS_KMH[0],
        speed_max_kmh=ev.SPEEDS_KMH[1], seed=seed, recording_id=f"field-{seed}",
        truth_series=True))
    return write_recording(path, rec)


def _ms(a: np.ndarray) -> float:
    return float(np.mean(np.asarray(a, float) ** 2))


def _segment_powers(reader: RecordingReader, a: int, b: int, vib: np.ndarray,
                    noise: np.ndarray, k: float, fs: float, sep_params) -> dict[str, float]:
    x0, _ = reader.ldv_span(a, b, body_correction=True)
    v, n = vib[a:b], noise[a:b]
    x0 = x0 + (k - 1.0) * n
    sep = separate(x0, fs, sep_params)
    vb, _ = split_bands(v, fs, sep_params.f_low_hz, sep_params.f_high_hz,
                        sep_params.filter_order)
    above = band_pass(sep.imputed, fs, sep_params.f_high_hz, 2 * sep_params.f_high_hz,
                      sep_params.filter_order)
    return {"x2": _ms(sep.vibration), "xi": _ms(sep.noise), "v": _ms(v), "vb": _ms(vb),
            "n": k * k * _ms(n), "leak": _ms(sep.vibration - vb), "above": _ms(above)}


def decompose(path: Path, k: float) -> dict[str, np.ndarray]:
    """Per sleeper: the parts (a)-(d) [dB], the true-centre estimate and the oracle's."""
    cfg = load_config("ballasted")
    sep_params = cfg.separation
    with h5py.File(path, "r") as f:
        truth = {name: f["truth"][name][()] for name in (
            "ldv_sleeper_times_s", "speed_kmh", "snr_db_surface", "snr_db_surface_band",
            "vibration_m_s", "noise_m_s")}
        fs, n_samples = float(f["ldv/velocity"].attrs["fs_hz"]), f["ldv/velocity"].shape[0]
    vib, noise = (truth[name].astype(float) for name in ("vibration_m_s", "noise_m_s"))
    plan = plan_centre_segments(truth["ldv_sleeper_times_s"], truth["speed_kmh"] / KMH_PER_MS,
                                fs_hz=fs, n_samples=n_samples,
                                sleeper_width_m=cfg.track.sleeper_width_m,
                                sleeper_spacing_m=cfg.track.sleeper_spacing_m)
    rows = []
    with RecordingReader(path, body_highpass_hz=sep_params.f_low_hz / 4) as reader:
        for i in range(plan.n_sleepers):
            rows.append(_segment_powers(reader, int(plan.start[i, 0]), int(plan.stop[i, 0]),
                                        vib, noise, k, fs, sep_params))
    p = {key: np.array([r[key] for r in rows]) for key in rows[0]}
    shift = -20 * np.log10(k)
    surface, band = truth["snr_db_surface"] + shift, truth["snr_db_surface_band"] + shift

    def db(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return 10 * np.log10(a / b)

    oracle = p["x2"] - p["leak"]
    f_lo, f_hi = sep_params.f_low_hz, sep_params.f_high_hz
    flat = p["x2"] - p["above"] * (f_hi - f_lo) / f_hi  # x1's [f_H, 2 f_H] density, flat
    return {"a_definition": db(p["vb"], p["v"]), "b_speckle_in_x2": db(p["x2"], p["vb"]),
            "c_noise_estimate": db(p["n"], p["xi"]), "d_window": db(p["v"], p["n"]) - surface,
            "estimate_db": db(p["x2"], p["xi"]),
            "oracle_db": np.where(oracle > 0, db(np.maximum(oracle, 1e-300), p["xi"]), np.nan),
            "flat_db": np.where(flat > 0, db(np.maximum(flat, 1e-300), p["xi"]), np.nan),
            "truth_db": surface, "truth_band_db": band, "speed_kmh": truth["speed_kmh"]}


def _alignment(cache: Path, path: Path, seed: int, jitter_ms: float, k: float,
               parts: dict[str, np.ndarray]) -> np.ndarray:
    """(e): the pipeline's SNR (default options, camera jitter J) minus the true-centre one."""
    if k != 1:
        return np.full(parts["estimate_db"].shape, np.nan)
    run_path = ev._with_jitter(cache, path, "field-series", seed, jitter_ms)
    run = ev._run(cache, run_path, "adaptive", 1.0, 0.0)
    return np.asarray(run["snr_db"], float) - parts["estimate_db"]


def _line(label: str, parts: dict[str, np.ndarray]) -> str:
    def med(e: np.ndarray) -> str:
        return f"{np.nanmedian(e):+6.2f}"

    full = parts["estimate_db"] - parts["truth_db"]
    band = parts["estimate_db"] - parts["truth_band_db"]
    oracle_band = parts["oracle_db"] - parts["truth_band_db"]
    flat_full, flat_band = (parts["flat_db"] - parts[t] for t in ("truth_db", "truth_band_db"))
    cells = " ".join(med(parts[name]) for name in PARTS)
    return (f"{label:24s} true SNR {np.median(parts['truth_db']):+6.1f} "
            f"(band {np.median(parts['truth_band_db']):+6.1f}) dB | (a)-(d) {cells} | "
            f"error full {med(full)} (|{np.nanmedian(np.abs(full)):.2f}|) band {med(band)} "
            f"(|{np.nanmedian(np.abs(band)):.2f}|) | oracle band "
            f"|{np.nanmedian(np.abs(oracle_band)):.2f}| | flat correction full {med(flat_full)} "
            f"band {med(flat_band)} | (e) J=1,4 ms "
            f"{med(parts['e_alignment_1ms'])} {med(parts['e_alignment_4ms'])}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--cache", type=Path, default=Path("/tmp/railldv-decompose-snr"))
    parser.add_argument("--seeds", default="1,2")
    parser.add_argument("--noise-scales", default="1,0.5,0.25,0.125")
    args = parser.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    seeds = [int(s) for s in args.seeds.split(",")]
    out = {}
    for k in (float(s) for s in args.noise_scales.split(",")):
        merged: dict[str, list[np.ndarray]] = {}
        for seed in seeds:
            path = _recording(args.cache, seed)
            parts = decompose(path, k)
            for jitter in (1.0, 4.0):
                parts[f"e_alignment_{jitter:g}ms"] = _alignment(args.cache, path, seed,
                                                                jitter, k, parts)
            for key, value in parts.items():
                merged.setdefault(key, []).append(value)
        parts = {key: np.concatenate(v) for key, v in merged.items()}
        print(_line(f"noise x{k:g}, seeds {args.seeds}", parts), flush=True)
        out[f"{k:g}"] = {key: v.tolist() for key, v in parts.items()}
    (args.cache / f"decompose-{args.seeds}.json").write_text(json.dumps(out))


if __name__ == "__main__":
    main()
