"""``railldv import``: convert a source recording (CSV, TDMS, MAT, HDF5, ...) to canonical HDF5."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Annotated

import typer

from railldv.cli._common import console, styled
from railldv.errors import StoreError


def import_recording(
    src: Annotated[Path, typer.Argument(
        help="Source file (.csv, .txt, .tdms, .mat, .h5, .hdf5, or a format a railldv.readers "
        "plugin adds).")],
    mapping: Annotated[
        Path, typer.Option("--mapping", "-m", help="TOML file naming the source channels.")
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Canonical recording to write (.h5).")],
    force: Annotated[
        bool, typer.Option("--force", help="Replace OUT if it exists.")
    ] = False,
    recording_id: Annotated[
        str | None, typer.Option("--id", help="Recording id (default: mapping, else file stem).")
    ] = None,
    compression: Annotated[
        str | None, typer.Option("--compression", help="HDF5 compression: gzip or lzf.")
    ] = None,
) -> None:
    """Import SRC through the channel mapping and write the canonical recording OUT."""
    from railldv.io import convert_recording
    from railldv.io.destination import check_destination
    from railldv.processing.sync import SyncWarning, synchronise

    if compression not in (None, "gzip", "lzf"):
        raise StoreError(f"--compression must be gzip or lzf, got {compression!r}")
    check_destination(out, create=False)  # a folder, under a file, a name too long: say so
    if out.exists() and not force:
        raise StoreError(f"{out} exists; pass --force to replace it")
    rec = convert_recording(src, mapping, out, overwrite=force, recording_id=recording_id,
                            compression=compression)
    ldv = rec.ldv_velocity
    refs = rec.ldv_reference_times_s
    sleepers = (f"{rec.n_sleepers} sleepers" if rec.has_camera else
                "no camera (camera-free: the sleepers are found in the LDV signal when "
                "processed" + ("" if rec.signal_level is None else ", with its signal level")
                + ")")
    console.print(
        f"wrote {out}: recording {rec.recording_id!r}, LDV {ldv.n_samples} samples at "
        f"{ldv.fs_hz:g} Hz ({ldv.duration_s:.3f} s), {sleepers}, "
        f"{0 if refs is None else len(refs)} reference objects",
        highlight=False, soft_wrap=True,
    )
    if not rec.has_camera:
        return
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SyncWarning)
        sync = synchronise(rec.camera_reference_times_s, refs)
    console.print(f"clock sync {sync.summary()}", highlight=False, soft_wrap=True)
    for warning in caught:
        console.print(styled("warning:", "yellow", warning.message), highlight=False,
                      soft_wrap=True)
