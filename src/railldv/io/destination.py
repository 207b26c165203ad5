"""Where a file is written: a destination checked first, and every OS failure said plainly.

:func:`writing` wraps a write (through :func:`railldv.fileio.atomic_path`) so that a
destination that is a folder, lies under a file, cannot be created, is read-only, is
on a full disk or has too long a name ends in one :class:`~railldv.errors.StoreError`
that names the file and what to change, instead of a bare ``OSError``.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from railldv.errors import StoreError
from railldv.fileio import describe_os_error


def write_error(path: Path, exc: OSError) -> StoreError:
    """A :class:`StoreError` naming ``path``, why writing it failed and what to change."""
    return StoreError(describe_os_error(exc, path))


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
