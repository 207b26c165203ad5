"""Safe file writing: never leave a half-written file where a result should be.

Everything railldv writes goes to a temporary file in the destination folder
and is renamed into place only when complete (``os.replace`` is atomic on POSIX
and Windows for files on the same filesystem).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from railldv.errors import StoreError

if TYPE_CHECKING:
    import pandas as pd


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it to ``path`` on success.

    On an exception the temporary file is removed and ``path`` is untouched.
    With ``overwrite=False`` an existing ``path`` raises :class:`StoreError`
    before anything is written.
    """
    dest = Path(path)
    if not overwrite and dest.exists():
        raise StoreError(f"{dest} exists; choose another output path or remove it first")
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StoreError(f"cannot create folder {dest.parent}: {exc.strerror}") from exc
    fd, tmp_name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp creates 0600; results are ordinary files, so honour the user's umask.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


#: Rows per Parquet row group: the writer buffers one group (a single group of 33 300
#: sleeper rows raised the peak by ~900 B per row; in groups of this size, by ~300 B).
PARQUET_ROW_GROUP = 16384


def write_table(frame: pd.DataFrame, folder: str | os.PathLike, stem: str,
                metadata: Mapping[str, str] | None = None) -> dict[str, Path]:
    """Write ``frame`` as ``stem.parquet`` and ``stem.csv`` in ``folder``, each atomically.

    ``metadata`` goes into the Parquet schema metadata (e.g. the resolved configuration
    and the railldv version), so a table carries what made it.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(folder)
    paths = {"parquet": out / f"{stem}.parquet", "csv": out / f"{stem}.csv"}
    table = pa.Table.from_pandas(frame, preserve_index=False)
    if metadata:
        extra = {k.encode(): v.encode() for k, v in metadata.items()}
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), **extra})
    try:
        with atomic_path(paths["parquet"]) as tmp:
            # Row groups of PARQUET_ROW_GROUP rows: the writer buffers one group, not the table.
            pq.write_table(table, tmp, row_group_size=PARQUET_ROW_GROUP)
        del table  # the Arrow copy is not held while the CSV is written
        with atomic_path(paths["csv"]) as tmp:
            frame.to_csv(tmp, index=False)
    except OSError as exc:
        raise StoreError(f"{out}: cannot write the {stem} table ({exc})") from exc
    return paths
