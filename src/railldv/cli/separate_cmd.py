"""``railldv separate``: vibration-noise separation of one LDV signal in an HDF5 file."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from railldv.cli._common import ConfigOption, SetOption, console, progress_bar, resolve_config
from railldv.errors import RecordingError, StoreError

DEFAULT_DATASET = "/ldv/velocity"


def read_signal(path: Path, dataset: str, fs_hz: float | None) -> tuple[Any, float, str]:
    """(samples, fs_hz, units) of a 1-D dataset; fs from ``fs_hz`` or the dataset's attr."""
    import h5py
    import numpy as np

    if not path.is_file():
        raise RecordingError(f"{path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise RecordingError(f"{path}: not a readable HDF5 file ({exc})") from None
    with f:
        ds = f.get(dataset)
        if not isinstance(ds, h5py.Dataset):
            raise RecordingError(
                f"{path}: no dataset {dataset!r}; choose one with --dataset (e.g. /ldv/velocity)"
            )
        if ds.ndim != 1 or ds.dtype.kind not in "biuf":
            raise RecordingError(
                f"{path}:{dataset} must be a 1-D real array, got shape {ds.shape} dtype {ds.dtype}"
            )
        data = np.asarray(ds[()], dtype=np.float64)
        attr_fs = ds.attrs.get("fs_hz")
        units = ds.attrs.get("units", "m/s")
    if fs_hz is None:
        if attr_fs is None:
            raise RecordingError(
                f"{path}:{dataset} has no fs_hz attribute; give the sampling rate with --fs"
            )
        fs_hz = float(attr_fs)
    units = units.decode() if isinstance(units, bytes) else str(units)
    return data, float(fs_hz), units


def write_separation(out: Path, sep, *, config_toml: str, source: str, units: str) -> None:
    """OUT.h5 with the components, the parameters, config and version as attributes."""
    import h5py

    from railldv.fileio import atomic_path
    from railldv.provenance import history_entry, package_version

    with atomic_path(out) as tmp, h5py.File(tmp, "w") as f:
        for name in ("vibration", "noise", "imputed", "large_spikes", "small_spikes", "raw"):
            ds = f.create_dataset(name, data=getattr(sep, name))
            ds.attrs["units"] = units
            ds.attrs["fs_hz"] = sep.fs_hz
        f.create_dataset("labelled", data=sep.labelled)
        f.attrs["fs_hz"] = sep.fs_hz
        f.attrs["params_json"] = sep.params.model_dump_json()
        f.attrs["config_toml"] = config_toml
        f.attrs["railldv_version"] = package_version()
        f.attrs["source"] = source
        f.attrs["history_json"] = json.dumps(
            [history_entry("separate", **sep.params.model_dump(), fs_hz=sep.fs_hz, source=source)]
        )


def separate(
    input_h5: Annotated[Path, typer.Argument(help="HDF5 file with a 1-D LDV signal.")],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Output .h5 (a .png is written beside it).")
    ],
    dataset: Annotated[
        str, typer.Option("--dataset", "-d", help="Dataset path of the signal.")
    ] = DEFAULT_DATASET,
    fs: Annotated[
        float | None,
        typer.Option("--fs", help="Sampling rate [Hz] (default: the fs_hz attribute)."),
    ] = None,
    config: ConfigOption = "vtrack",
    overrides: SetOption = None,
    spike_percent: Annotated[
        float | None, typer.Option("--spike-percent", help="P%: share of labelled samples [%].")
    ] = None,
    ar_order: Annotated[int | None, typer.Option("--ar-order", help="p_A, AR order.")] = None,
    f_low: Annotated[float | None, typer.Option("--f-low", help="f_L [Hz] (0: low-pass).")] = None,
    f_high: Annotated[float | None, typer.Option("--f-high", help="f_H [Hz].")] = None,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace OUT if it exists.")
    ] = False,
) -> None:
    """Separate sleeper vibration from speckle noise (Steps 1-3, Section 3.1 of the paper)."""
    from railldv.separation import separate as run_separation
    from railldv.viz import save_figure
    from railldv.viz.separation import plot_separation

    extra = [f"separation.{key}={value}" for key, value in (
        ("spike_percent", spike_percent), ("ar_order", ar_order), ("f_low_hz", f_low),
        ("f_high_hz", f_high)) if value is not None]
    cfg = resolve_config(config, [*(overrides or []), *extra])
    out_h5 = out if out.suffix.lower() in {".h5", ".hdf5"} else out.with_suffix(".h5")
    if out_h5.resolve() == input_h5.resolve():
        raise StoreError(f"{out_h5} is the input file; choose another --out")
    if out_h5.exists() and not overwrite:
        raise StoreError(f"{out_h5} exists; pass --overwrite to replace it")
    data, fs_hz, units = read_signal(input_h5, dataset, fs)
    start = time.perf_counter()
    with progress_bar(f"separating {data.shape[0]:,} samples", 1) as bar:
        sep = run_separation(data, fs_hz, cfg.separation)
        bar.advance(bar.tasks[0].id)
    elapsed = time.perf_counter() - start
    write_separation(out_h5, sep, config_toml=cfg.to_toml(), source=f"{input_h5}:{dataset}",
                     units=units)
    png = save_figure(plot_separation(sep, title=f"{input_h5.name}:{dataset}"),
                      out_h5.with_suffix(".png"))
    console.print(
        f"{data.shape[0]:,} samples in {elapsed:.3f} s; {int(sep.labelled.sum()):,} labelled; "
        f"wrote {out_h5} and {png}",
        highlight=False,
    )
