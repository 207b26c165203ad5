"""``railldv separate``: vibration-noise separation of one LDV signal in an HDF5 file."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from railldv.cli._common import SetOption, console, progress_bar, resolve_config
from railldv.errors import RecordingError, StoreError

DEFAULT_DATASET = "/ldv/velocity"


def read_signal(path: Path, dataset: str, fs_hz: float | None) -> tuple[Any, float, str]:
    """(samples, fs_hz, units) of a 1-D dataset; fs from ``fs_hz`` or the dataset's attr."""
    from railldv.io.hdf5 import read_signal_dataset

    data, attrs = read_signal_dataset(path, dataset)
    if fs_hz is None:
        if attrs.get("fs_hz") is None:
            raise RecordingError(
                f"{path}:{dataset} has no fs_hz attribute; give the sampling rate with --fs"
            )
        fs_hz = float(attrs["fs_hz"])
    return data, float(fs_hz), str(attrs.get("units", "m/s"))


def default_preset(path: Path) -> str:
    """The preset of the kind of file: the field or lab band for a recording, else the
    simulation's (the API's ``separate`` takes its parameters from the caller)."""
    from railldv.config import LAB_PRESET, PROCESS_PRESET, SIMULATION_PRESET
    from railldv.io.native import recording_kind

    kind = recording_kind(path) if path.is_file() else None
    return {"field": PROCESS_PRESET, "lab": LAB_PRESET}.get(kind, SIMULATION_PRESET)


def write_separation(out: Path, sep, *, config_toml: str, source: str, units: str) -> None:
    """OUT.h5 with the components, the parameters, config and version as attributes."""
    from railldv.io.hdf5 import write_datasets
    from railldv.provenance import history_entry, package_version

    names = ("vibration", "noise", "imputed", "large_spikes", "small_spikes", "raw")
    datasets = {name: getattr(sep, name) for name in names}
    datasets["labelled"] = sep.labelled
    attrs = {
        "fs_hz": sep.fs_hz,
        "params_json": sep.params.model_dump_json(),
        "config_toml": config_toml,
        "railldv_version": package_version(),
        "source": source,
        "history_json": json.dumps([history_entry("separate", **sep.params.model_dump(),
                                                  fs_hz=sep.fs_hz, source=source)]),
    }
    write_datasets(out, datasets, attrs=attrs,
                   dataset_attrs={n: {"units": units, "fs_hz": sep.fs_hz} for n in names})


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
    config: Annotated[str | None, typer.Option(
        "--config", "-c",
        help="Preset name (vtrack, vtrack-lab, ballasted) or a TOML file (default: ballasted "
             "for a field recording, vtrack-lab for a laboratory one, vtrack otherwise).",
    )] = None,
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
    cfg = resolve_config(config or default_preset(input_h5), [*(overrides or []), *extra])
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
