"""Where a file is written: a destination checked first, and every OS failure said plainly.

:func:`writing` wraps a write (through :func:`railldv.fileio.atomic_path`) so that a
destination that is a folder, lies under a file, cannot be created, is read-only, is
on a full disk or has too long a name ends in one :class:`~railldv.errors.StoreError`
that names the file and what to change, instead of a bare ``OSError``.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
from collections.abc import Iterator
from pathlib import Path

from railldv.errors import StoreError

_FIXES = {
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


def _code(exc: OSError) -> int | None:
    """The errno of ``exc``; HDF5 failures carry it in their message (``errno = 28``)."""
    if exc.errno:
        return exc.errno
    found = re.search(r"errno = (\d+)", str(exc))
    return int(found.group(1)) if found else None


def write_error(path: Path, exc: OSError) -> StoreError:
    """A :class:`StoreError` naming ``path``, why writing it failed and what to change."""
    code = _code(exc)
    why = _FIXES.get(code) if code is not None else None
    if why is None:
        reason = exc.strerror or " ".join(str(exc).split()) or type(exc).__name__
        why = f"{reason}; check the destination and try again"
    return StoreError(f"cannot write {path}: {why} (nothing was written)")


def check_destination(path: str | os.PathLike, *, create: bool = True) -> Path:
    """Check that ``path`` can be a file (and with ``create``, make its folder); return it.

    Raises :class:`StoreError` when ``path`` is a folder, lies under a file, its name is
    too long, or its folder cannot be created (read-only, ...), saying what to change.
    """
    dest = Path(path)
    try:
        _check_not_folder(dest)
        if create:
            dest.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_error(dest, exc) from exc
    return dest


def _check_not_folder(dest: Path) -> None:
    if dest.is_dir():
        raise StoreError(f"cannot write {dest}: it is a folder; give the path of the file "
                         f"to write, e.g. {dest / 'recording.h5'}")
    for parent in dest.parents:
        if parent.is_symlink() and not parent.exists():
            raise StoreError(f"cannot write {dest}: {parent} is a link to "
                             f"{os.readlink(parent)}, which does not exist; create it or "
                             "choose another folder")
        if parent.exists():
            if not parent.is_dir():
                raise StoreError(f"cannot write {dest}: {parent} is a file, not a folder; "
                                 "choose a path whose folders are folders")
            return


@contextlib.contextmanager
def writing(path: str | os.PathLike) -> Iterator[Path]:
    """Check the destination (:func:`check_destination`), then turn any ``OSError`` of
    the write inside the block into a :class:`StoreError` naming ``path``.

    Only the destination's failures belong here: read the sources in the block through
    calls that raise :class:`~railldv.errors.RecordingError` (not ``OSError``).
    """
    dest = check_destination(path)
    try:
        yield dest
    except OSError as exc:
        raise write_error(dest, exc) from exc
