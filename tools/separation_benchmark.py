"""Method-by-speed tables of the separation benchmark (railldv.studies.separation_benchmark).

    python tools/separation_benchmark.py --role held-out --seeds 3 [--methods default,paper]

Cases (track runs and noise) are cached in .cache/separation-benchmark/ keyed by their
settings, scores in a CSV beside them; a rerun only computes what is missing or was
computed by another version of the code (``code_version``). The table
printed per noise source: mean vibration / noise correlation of each method per (speed,
SNR), the oracle baseline (best simple method and parameter per case group, chosen with
the truth) and the default's margin over it.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import pickle
import sys
import time
from collections import defaultdict
from functools import partial
from pathlib import Path

import numpy as np

from railldv.config import RailLdvConfig
from railldv.studies import separation_benchmark as sb

CACHE = Path(__file__).resolve().parents[1] / ".cache" / "separation-benchmark"
SLEEPERS = (11, 13)


def _key(*parts) -> str:
    return hashlib.blake2b(repr(parts).encode(), digest_size=6).hexdigest()


def load_cases(role: str, n_seeds: int, speeds, sources) -> list[sb.Case]:
    CACHE.mkdir(parents=True, exist_ok=True)
    out = []
    config = RailLdvConfig()
    for speed in speeds:
        for index in range(n_seeds):
            path = CACHE / f"cases-{role}-{speed:g}-{index}-{_key(SLEEPERS, sb.SNRS_DB)}.pkl"
            if not path.exists():
                cases = sb.make_cases(config, role=role, n_seeds=index + 1, sleepers=SLEEPERS,
                                      speeds_kmh=(speed,), first_seed=index)
                tmp = path.with_suffix(".tmp")
                tmp.write_bytes(pickle.dumps(cases))
                tmp.replace(path)
                print(f"built {path.name}", file=sys.stderr)
            out += [c for c in pickle.loads(path.read_bytes()) if c.source in sources]
    return out


def settings_of(name: str) -> dict:
    """The SeparationParams updates of a method named "robust:key=value;key=value"."""
    text = name.partition(":")[2]
    return {k: float(v) if "." in v else int(v)
            for k, v in (kv.split("=") for kv in text.split(";") if kv)}


def methods_by_name(names: list[str]) -> dict:
    from railldv.separation import METHODS

    grid = sb.baseline_grid()
    out = {}
    for name in names:
        if name == "baselines":
            out.update(grid)
        elif name in grid:
            out[name] = grid[name]
        elif ":" in name:  # "robust:robust_threshold=4,robust_iterations=2"
            out[name] = partial(METHODS[name.partition(":")[0]], params=settings_of(name))
        else:
            out[name] = METHODS[name]
    return out


def code_version() -> str:
    """A hash of the sources a score depends on: the separation package, the separation
    defaults, the scoring (studies/separation_benchmark.py) and the correlation
    (metrics.py). A score cached under another version is computed again (the
    ninth session compared two settings on tuning scores of which half were cached by an
    older code under the same method name)."""
    src = Path(sb.__file__).resolve().parents[1]
    files = [*sorted((src / "separation").glob("*.py")), src / "config" / "measurement.py",
             src / "studies" / "separation_benchmark.py", src / "metrics.py"]
    return _key(*(f.read_bytes() for f in files))


def cached_scores(cases, methods: dict, tag: str) -> list[sb.Score]:
    """Scores of ``methods`` on ``cases``; methods named in ``--recompute``, and scores
    cached by another version of the code (:func:`code_version`), run again."""
    path = CACHE / f"scores-{tag}.csv"
    fields = [f.name for f in dataclasses.fields(sb.Score)] + ["code"]
    version = code_version()
    have: dict[tuple, sb.Score] = {}
    codes: dict[tuple, str] = {}
    if path.exists():
        with path.open() as fh:
            for row in csv.DictReader(fh):
                s = sb.Score(row["source"], float(row["speed_kmh"]), float(row["snr_db"]),
                             row["role"], int(row["seed_index"]), int(row["sleeper"]),
                             row["method"], float(row["vibration_corr"]),
                             float(row["noise_corr"]))
                k = (s.source, s.speed_kmh, s.snr_db, s.role, s.seed_index, s.sleeper,
                     s.method)
                have[k], codes[k] = s, row.get("code") or ""
    timing: dict[str, float] = defaultdict(float)
    for case in cases:
        for name, fn in methods.items():
            k = (case.source, case.speed_kmh, case.snr_db, case.role, case.seed_index,
                 case.sleeper, name)
            if k in have and codes[k] == version and name not in RECOMPUTE:
                continue
            t0 = time.perf_counter()
            sep = fn(case.signal, case.fs_hz)
            timing[name] += time.perf_counter() - t0
            have[k] = sb.score(case, name, np.asarray(sep.vibration), np.asarray(sep.noise))
            codes[k] = version
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        for k, s in have.items():
            w.writerow({**dataclasses.asdict(s), "code": codes[k]})
    tmp.replace(path)
    for name, t in timing.items():
        print(f"  {name}: {t:.2f} s", file=sys.stderr)
    names = set(methods)
    return [s for s in have.values() if s.method in names]


RECOMPUTE: set[str] = set()


def check_kernel_cache(cases, names: list[str]) -> None:
    """Exit if the one-call kernel differs from the step-by-step path on a dropout-free
    case of each speed, for each setting of the robust method among ``names``. Numba alone
    keys ``_fused.separate_kernel``'s cache on its own file, so after a change to a kernel
    it calls a warm cache ran the old code (a held-out run of the eighth session was lost
    to it); railldv._kernel_cache now keys it on every kernel module, and this stays as a
    cheap guard (or where RAILLDV_KERNEL_CACHE_KEY=file)."""
    from railldv.config import SeparationParams
    from railldv.separation import method
    from railldv.separation.spikes import spike_count

    checked = {}  # one dropout-free case per speed: the low speeds run the Wiener filter
    for c in cases:
        if c.speed_kmh not in checked and np.isfinite(c.signal).all():
            checked[c.speed_kmh] = c
    settings = [{}] if {"default", "robust"} & set(names) else []
    for name in names:
        if name.partition(":")[0] in ("default", "robust") and ":" in name:
            settings.append(settings_of(name))
    for update in settings:
        p = SeparationParams(**update)
        for case in checked.values():
            x = case.signal
            scale = float(np.max(np.abs(x)))
            fused = method._separate_fused(x, case.fs_hz, p, scale,
                                           spike_count(x.shape[0], p.spike_percent))
            stepwise = method._separate_stepwise(x, case.fs_hz, p, scale)
            if np.array_equal(fused.vibration, stepwise.vibration):
                continue
            raise SystemExit(f"the one-call kernel differs from the step-by-step path with "
                             f"{update or 'the defaults'} at {case.speed_kmh:g} km/h: its "
                             f"numba cache is stale; delete the cache (NUMBA_CACHE_DIR) and "
                             f"run again")


def table(scores: list[sb.Score], show: list[str], source: str) -> str:
    grid = set(sb.baseline_grid())
    groups: dict[tuple, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for s in scores:
        if s.source == source:
            groups[(s.snr_db, s.speed_kmh)][s.method].append((s.vibration_corr, s.noise_corr))
    lines = [f"### {source}", "",
             "| SNR dB | km/h | oracle baseline | " + " | ".join(show) + " | default - oracle |",
             "|---|---|---|" + "---|" * len(show) + "---|"]
    for (snr, speed), by in sorted(groups.items()):
        means = {m: np.mean(v, axis=0) for m, v in by.items()}
        base = [m for m in means if m in grid]
        best = max(base, key=lambda m: means[m][0]) if base else None
        cells = [f"{means[m][0]:.3f}/{means[m][1]:.3f}" if m in means else "-" for m in show]
        oracle = f"{best} {means[best][0]:.3f}" if best else "-"
        margin = (f"{means['default'][0] - means[best][0]:+.3f}"
                  if best and "default" in means else "-")
        lines.append(f"| {snr:+g} | {speed:g} | {oracle} | " + " | ".join(cells)
                     + f" | {margin} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--role", default="tuning", choices=sb.ROLES)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--speeds", default=",".join(f"{v:g}" for v in sb.SPEEDS_KMH))
    ap.add_argument("--sources", default=",".join(sb.SOURCES))
    ap.add_argument("--methods", default="baselines,paper,default")
    ap.add_argument("--recompute", default="")
    args = ap.parse_args(argv)
    RECOMPUTE.update(m for m in args.recompute.split(",") if m)
    speeds = [float(v) for v in args.speeds.split(",")]
    sources = args.sources.split(",")
    cases = load_cases(args.role, args.seeds, speeds, sources)
    names = args.methods.split(",")  # settings of one method separated by ";"
    methods = methods_by_name(names)
    check_kernel_cache(cases, names)
    scores = cached_scores(cases, methods, args.role)
    show = [m for m in names if m != "baselines"]
    print(f"{args.role} seeds, {args.seeds} seeds x {len(SLEEPERS)} sleepers per cell; "
          "cells: vibration/noise correlation\n")
    for source in sources:
        print(table(scores, show, source) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
