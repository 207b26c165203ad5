"""Safe file writing: never leave a half-written file where a result should be.

Everything railldv writes goes to a temporary file in the destination folder
and is renamed into place only when complete (``os.replace`` is atomic on POSIX
and Windows for files on the same filesystem).
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from railldv.errors import StoreError

if TYPE_CHECKING:
    import pandas as pd


# What each OS failure of a write means to the user and what to change: the one table
# for every writer (files, HDF5, the results database).
_HINTS = {
    errno.EROFS: "the destination is on a read-only file system; write to a writable folder",
    errno.EACCES: "permission denied; write to a folder you may write to, or change its "
                  "permissions",
    errno.EPERM: "operation not permitted; write to a folder you may write to",
    errno.ENOSPC: "no space left on the device; free some space or write to another disk",
    errno.EDQUOT: "the disk quota is exceeded; free some space or write to another disk",
    errno.ENAMETOOLONG: "the file name or path is too long; choose a shorter name or folder",
    errno.ENOTDIR: "a part of the path is a file, not a folder; choose a path whose "
                   "folders are folders",
    errno.EISDIR: "it is a folder; give the path of the file to write",
    errno.EEXIST: "a file of that name is in the way of its folder; choose another path",
    errno.ENOENT: "its folder does not exist and cannot be created; choose an existing "
                  "folder",
}

# ``atomic_path``'s temporary files: ".<name>.<8 random characters>.tmp".
_TEMPORARY = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")


def os_error_code(exc: OSError) -> int | None:
    """The errno of ``exc``; HDF5 failures carry it in their message only (``errno = 28``)."""
    if exc.errno:
        return exc.errno
    found = re.search(r"errno = (\d+)", str(exc))
    return int(found.group(1)) if found else None


def describe_os_error(exc: OSError, path: str | os.PathLike | None = None) -> str:
    """One line: which path could not be written, why, and what to change."""
    where = path if path is not None else exc.filename
    why = _HINTS.get(os_error_code(exc) or 0)
    if why is None:
        reason = exc.strerror or " ".join(str(exc).split()) or type(exc).__name__
        why = f"{reason}; check the destination and try again"
    target = f"cannot write {where}" if where is not None else "cannot write"
    return f"{target}: {why} (nothing was written)"


def clean_temporaries(folder: str | os.PathLike, *, older_than: float) -> list[Path]:
    """Delete railldv's temporary files (:func:`atomic_path`) left by a killed run.

    Looks in ``folder``, its sub-folders and their sub-folders; only names of
    :func:`atomic_path`'s pattern last modified before ``older_than`` (a
    ``time.time()``) are removed, so other files and a running write are left alone.
    """
    root = Path(folder)
    removed: list[Path] = []
    for pattern in ("*", "*/*", "*/*/*"):
        for path in root.glob(pattern):
            try:
                if (_TEMPORARY.match(path.name) and path.is_file()
                        and path.stat().st_mtime < older_than):
                    path.unlink()
                    removed.append(path)
            except OSError:
                continue  # vanished or not ours to remove: leave it
    return removed


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it to ``path`` on success.

    On an exception the temporary file is removed and ``path`` is untouched; an
    ``OSError`` (read-only or full disk, a name too long) becomes a one-line
    :class:`StoreError` saying how to fix it. With ``overwrite=False`` an existing
    ``path`` raises :class:`StoreError` before anything is written.
    """
    dest = Path(path)
    if not overwrite and dest.exists():
        raise StoreError(f"{dest} exists; choose another output path or remove it first")
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp",
                                        dir=dest.parent)
    except OSError as exc:
        raise StoreError(describe_os_error(exc, dest)) from exc
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp creates 0600; results are ordinary files, so honour the user's umask.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        os.replace(tmp, dest)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        if isinstance(exc, OSError) and not isinstance(exc, StoreError):
            raise StoreError(describe_os_error(exc, dest)) from exc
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


class TableWriter:
    """``stem.parquet`` and ``stem.csv`` in ``folder``, written a frame at a time.

    A context manager: :meth:`write` appends rows (held until :data:`PARQUET_ROW_GROUP`
    of them make a row group, so memory is bounded by a group, not the table);
    leaving the ``with`` block without an exception writes the rest, the ``metadata``
    (set it before; it goes into the Parquet file's key-value metadata, read back as
    the schema metadata) and renames both files into place (:func:`atomic_path`). With
    an exception neither file appears. The files equal :func:`write_table`'s of the
    concatenated frames.
    """

    def __init__(self, folder: str | os.PathLike, stem: str) -> None:
        out = Path(folder)
        self.paths = {"parquet": out / f"{stem}.parquet", "csv": out / f"{stem}.csv"}
        self.metadata: dict[str, str] = {}
        self.n_rows = 0
        self._pending: list[pd.DataFrame] = []
        self._pending_rows = 0
        self._writer = None
        self._stack = contextlib.ExitStack()

    def __enter__(self) -> TableWriter:
        with self._stack as stack:
            self._parquet = stack.enter_context(atomic_path(self.paths["parquet"]))
            csv = stack.enter_context(atomic_path(self.paths["csv"]))
            self._csv = stack.enter_context(open(csv, "w", encoding="utf-8", newline=""))
            self._stack = stack.pop_all()
        return self

    def write(self, frame: pd.DataFrame) -> None:
        """Append ``frame``'s rows (the same columns and types every time)."""
        self._pending.append(frame)
        self._pending_rows += len(frame)
        if self._pending_rows >= PARQUET_ROW_GROUP:
            self._flush()

    def _flush(self, *, last: bool = False) -> None:
        """Write whole row groups of the pending rows (``last``: all of them)."""
        import pandas as pd
        import pyarrow as pa
        import pyarrow.parquet as pq

        group = PARQUET_ROW_GROUP
        n = self._pending_rows if last else self._pending_rows // group * group
        if n == 0:
            return
        frame = pd.concat(self._pending, ignore_index=True) if len(self._pending) > 1 \
            else self._pending[0].reset_index(drop=True)
        rest = frame.iloc[n:]
        frame = frame.iloc[:n]
        self._pending, self._pending_rows = ([rest], len(rest)) if len(rest) else ([], 0)
        table = pa.Table.from_pandas(frame, preserve_index=False)
        if self._writer is None:
            # store_schema=False: the key-value metadata added at the end is then the
            # schema metadata readers see (pyarrow.parquet.read_schema).
            self._writer = pq.ParquetWriter(self._parquet, table.schema, store_schema=False)
        self._writer.write_table(table, row_group_size=group)
        del table
        frame.to_csv(self._csv, index=False, header=self.n_rows == 0)
        self.n_rows += len(frame)

    def __exit__(self, *exc: object) -> None:
        try:
            if exc[0] is None:
                try:
                    self._flush(last=True)
                    if self._writer is None:
                        raise StoreError(f"{self.paths['parquet']}: no rows were written")
                    self._writer.add_key_value_metadata(
                        {k.encode(): v.encode() for k, v in self.metadata.items()})
                except OSError as exc_os:
                    raise StoreError(describe_os_error(exc_os, self.paths["parquet"])) \
                        from exc_os
            if self._writer is not None:
                self._writer.close()
                import pyarrow as pa

                pa.default_memory_pool().release_unused()  # the row groups' buffers
        except BaseException as failure:
            self._stack.__exit__(type(failure), failure, failure.__traceback__)
            raise
        self._stack.__exit__(*exc)
