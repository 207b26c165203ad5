"""Camera-free sleeper detection against the truth of synthetic recordings.

Builds (and caches under ``--cache``) synthetic recordings at constant speeds
and with a speed varying along the run, from both generators
(:mod:`railldv.synthetic.simple`, resonant processes; :mod:`railldv.synthetic.field`,
track dynamics), runs :func:`railldv.processing.passages.find_passages` with and
without the signal-level channel, and prints found fraction, centre-time and
speed errors per case. Seeds: ``--seeds`` (report only held-out ones: the
detector was developed on seeds 1-2 of the simple generator).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from railldv.config import load_config
from railldv.io import read_recording, write_recording
from railldv.processing.agreement import compare_passages
from railldv.processing.passages import find_passages
from railldv.speckle.surface import SurfaceScattering

CASES = {"5": (5, 5, "smooth"), "10": (10, 10, "smooth"), "20": (20, 20, "smooth"),
         "30": (30, 30, "smooth"), "5-30": (5, 30, "smooth"), "ramp5-30": (5, 30, "ramp")}


def build(kind: str, case: tuple[float, float, str], seed: int, path: Path) -> Path:
    if path.is_file():
        return path
    lo, hi, profile = case
    if kind == "simple":
        from railldv.synthetic.simple import SimpleFieldSpec, simple_field_recording

        rec = simple_field_recording(SimpleFieldSpec(
            n_sleepers=60, speed_min_kmh=lo, speed_max_kmh=hi, seed=seed, camera=False,
            scattering=SurfaceScattering(), recording_id=path.stem, speed_profile=profile))
    else:
        from railldv.synthetic.field import SynthSpec, synthetic_recording

        rec = synthetic_recording(load_config("ballasted"), SynthSpec(
            n_sleepers=60, speed_min_kmh=lo, speed_max_kmh=hi, seed=seed, camera=False,
            n_simulated_speeds=1 if lo == hi else 3, n_references=4,
            recording_id=path.stem, speed_profile=profile))
    return write_recording(path, rec)


def evaluate(path: Path, level: bool) -> dict:
    rec = read_recording(path, lazy=False)
    truth_t = np.asarray(rec.truth["ldv_sleeper_times_s"])
    truth_v = np.asarray(rec.truth["speed_kmh"]) / 3.6
    try:
        found = find_passages(rec.ldv_velocity, rec.track.sleeper_spacing_m,
                              rec.track.sleeper_width_m,
                              signal_level=rec.signal_level if level else None)
    except Exception as exc:  # report, do not stop the table
        return {"error": str(exc)}
    a = compare_passages(found.centre_times_s, found.speeds_m_s, truth_t, truth_v)
    return {"found": a.found_fraction, "extra": a.n_extra,
            "time_ms": a.median_abs_time_error_s * 1e3, "time_p95_ms": a.p95_abs_time_error_s * 1e3,
            "speed_pct": a.median_abs_speed_error * 100,
            "speed_p95_pct": a.p95_abs_speed_error * 100, "median_z": found.median_z,
            "min_conf": float(found.confidence.min())}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cache", type=Path, default=Path("/tmp/railldv-passages"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[11, 12])
    ap.add_argument("--kinds", nargs="+", default=["simple", "field"])
    ap.add_argument("--cases", nargs="+", default=list(CASES))
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    rows = []
    for kind in args.kinds:
        for case in args.cases:
            for seed in args.seeds:
                path = build(kind, CASES[case], seed, args.cache / f"{kind}-{case}-{seed}.h5")
                for level in (True, False):
                    row = {"kind": kind, "speed_kmh": case, "seed": seed, "level": level,
                           **evaluate(path, level)}
                    rows.append(row)
                    print(json.dumps(row), flush=True)
    if args.out:
        args.out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
