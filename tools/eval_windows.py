"""Training-seed comparison of segment windows and of an in-band noise correction.

Issue 15's directions for the adaptive weighting, measured on the tuning seeds (1-2)
only, on the recordings ``tools/eval_weighting.py`` caches. Per sleeper, with its
measured position uncertainty sigma (the pipeline's) and h = max(d/2 - k sigma, d/4):

- ``centre``: the whole crossing d / v at the estimated centre (Section 4);
- ``trim<k>``: one window of 2h, the part surely on the sleeper (the adaptive default
  uses k = ``window_margin_factor`` = 1);
- ``half<k>``: three windows of h at offsets -h/2, 0, +h/2 (all inside the 2h span),
  their SNR averaged in dB: several segments surely on the sleeper;
- ``trim+half<k>``: the four averaged.

``--correct`` also subtracts from the vibration power an estimate of the speckle noise
left in [f_L, f_H], the power of x1 in a reference band above f_H taken as flat
(power * (f_H - f_L) / bandwidth; floored at -10 dB of the vibration power).

    PYTHONPATH=src python tools/eval_windows.py /tmp/i15-eval/simple-1-j4.h5 ... \
        --out /tmp/i15-windows
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr
from threadpoolctl import threadpool_limits

from railldv.config import load_config
from railldv.io import read_recording
from railldv.metrics import nan_rms
from railldv.processing.blocks import RecordingReader
from railldv.processing.options import resolve_options
from railldv.processing.pipeline import prepare_recording
from railldv.separation import separate_batch
from railldv.separation.filters import band_pass

KS = (1.0, 2.0, 3.0)
REF_BANDS_HZ = ((300.0, 600.0), (600.0, 1200.0), (1200.0, 2400.0))


def windows(sigma_m: float, width_m: float) -> list[tuple[str, float, float]]:
    """(name, offset [m], length [m]) of every candidate window of one sleeper."""
    out = [("centre", 0.0, width_m)]
    for k in KS:
        h = max(width_m / 2 - k * sigma_m, width_m / 4)
        out.append((f"trim{k:g}", 0.0, 2 * h))
        out += [(f"half{k:g}_{j}", o, h) for j, o in enumerate((-h / 2, 0.0, h / 2))]
    return out


def measure(path: Path) -> dict:
    """Per sleeper and window: RMS x2, RMS xi and the reference-band powers of x1."""
    cfg = load_config("ballasted")
    prep = prepare_recording(path, cfg, resolve_options({"weighting": "centre"}))
    rec = read_recording(path, lazy=False)
    ldv, d, sep = rec.ldv_velocity, rec.track.sleeper_width_m, cfg.separation
    rows = []
    with threadpool_limits(limits=1), RecordingReader(
            path, body_highpass_hz=prep.body_highpass_hz if prep.body_correction
            else None) as reader:
        for i, (c, v, s) in enumerate(zip(prep.centre_times_s, prep.speeds_m_s,
                                          prep.position_sigma_m, strict=True)):
            segs, names = [], []
            for name, offset, length_m in windows(float(s), d):
                n = round(length_m / v * ldv.fs_hz)
                start = round((c + offset / v - ldv.t0_s) * ldv.fs_hz - (n - 1) / 2)
                if start >= 0 and start + n <= ldv.n_samples and n >= 200:
                    segs.append(reader.ldv_span(start, start + n,
                                                body_correction=prep.body_correction)[0])
                    names.append(name)
            row: dict = {"i": i}
            for name, out in zip(names, separate_batch(segs, ldv.fs_hz, sep), strict=True):
                refs = [float(np.mean(band_pass(out.imputed, ldv.fs_hz, a, b,
                                                sep.filter_order) ** 2))
                        for a, b in REF_BANDS_HZ]
                row[name] = (nan_rms(out.vibration), nan_rms(out.noise), refs)
            rows.append(row)
    return {"rows": rows, "truth": np.asarray(rec.truth["snr_db_surface"]).tolist(),
            "truth_band": np.asarray(rec.truth["snr_db_surface_band"]).tolist(),
            "band_hz": [sep.f_low_hz, sep.f_high_hz]}


def _snr_db(vib: float, noise: float, refs: list[float], band: int | None,
            band_hz: list[float]) -> float:
    power = vib * vib
    if band is not None:
        lo, hi = REF_BANDS_HZ[band]
        power = max(power - refs[band] * (band_hz[1] - band_hz[0]) / (hi - lo), 0.1 * power)
    return float(10 * np.log10(power / (noise * noise)))


def estimates(row: dict, band: int | None, band_hz: list[float]) -> dict[str, float]:
    got = {name: _snr_db(*value, band, band_hz) for name, value in row.items()
           if isinstance(value, list)}
    out = {name: got[name] for name in ["centre"] + [f"trim{k:g}" for k in KS] if name in got}
    for k in KS:
        halves = [got.get(f"half{k:g}_{j}") for j in range(3)]
        if all(h is not None for h in halves):
            out[f"half{k:g}"] = float(np.mean(halves))
            if f"trim{k:g}" in got:
                out[f"trim+half{k:g}"] = float(np.mean([*halves, got[f"trim{k:g}"]]))
    return out


def report(results: list[dict], band: int | None) -> None:
    for key in ("truth", "truth_band"):
        errors: dict[str, list] = {}
        for res in results:
            truth = np.asarray(res[key])
            per: dict[str, list] = {}
            for row in res["rows"]:
                for name, value in estimates(row, band, res["band_hz"]).items():
                    per.setdefault(name, []).append((value, truth[row["i"]]))
            for name, pairs in per.items():
                est, tru = np.array(pairs).T
                ok = np.isfinite(est) & np.isfinite(tru)
                errors.setdefault(name, []).append(
                    (est[ok] - tru[ok], spearmanr(est[ok], tru[ok]).statistic))
        label = ("none" if band is None else
                 "{:g}-{:g} Hz".format(*REF_BANDS_HZ[band]))
        print(f"correction {label}, {key}:")
        for name, runs in errors.items():
            e = np.concatenate([r[0] for r in runs])
            print(f"  {name:12s} median|err| {np.median(np.abs(e)):5.2f} dB  bias "
                  f"{np.median(e):+5.2f} dB  rho_min {min(r[1] for r in runs):.2f}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("recordings", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, default=Path("/tmp/railldv-eval-windows"))
    parser.add_argument("--correct", action="store_true")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    results = []
    for path in args.recordings:
        cached = args.out / f"{path.stem}.json"
        if not cached.exists():
            cached.write_text(json.dumps(measure(path)))
        results.append(json.loads(cached.read_text()))
    for band in (None, *range(len(REF_BANDS_HZ))) if args.correct else (None,):
        report(results, band)


if __name__ == "__main__":
    main()
