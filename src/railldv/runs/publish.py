"""Publish a recording's folder together with its database rows, or not at all.

Every file of a run is written into a staging folder ``OUT/.railldv-staging-<name>``.
Then, inside the database transaction that replaces the recording's rows, after the
new rows are inserted and before COMMIT, the folder is swapped in: the previous
``OUT/<name>`` is renamed to ``OUT/.railldv-old-<name>`` and the staging folder to
``OUT/<name>``. If the swap or the COMMIT fails, the swap is undone and the
transaction rolled back: the previous folder and rows stay. After the COMMIT the
previous folder is deleted.

A process killed between the swap and the COMMIT leaves the new folder with the old
rows and the previous folder as ``.railldv-old-<name>``; :func:`recover` (run at the
start of every batch, before anything is computed) sees that the folder's ``run.json``
does not match the database row and puts the previous folder back. Killed after the
COMMIT, the two match and only the leftover is deleted. Staging folders of runs that
never reached the swap are deleted. Either way a folder and its rows belong to the
same run.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

STAGING_PREFIX = ".railldv-staging-"
BACKUP_PREFIX = ".railldv-old-"


def staging_dir(final: Path) -> Path:
    """A fresh, empty staging folder for ``final`` (inside the same output folder)."""
    staging = final.parent / f"{STAGING_PREFIX}{final.name}"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    return staging


@contextlib.contextmanager
def staged(final: Path) -> Iterator[Path]:
    """:func:`staging_dir` of ``final`` for the ``with`` block, deleted if the block raises
    (publish it after the block with :func:`publish`)."""
    staging = staging_dir(final)
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _backup(final: Path) -> Path:
    return final.parent / f"{BACKUP_PREFIX}{final.name}"


def _swap_in(staging: Path, final: Path) -> None:
    backup = _backup(final)
    shutil.rmtree(backup, ignore_errors=True)
    if final.exists():
        os.replace(final, backup)
    try:
        os.replace(staging, final)
    except BaseException:
        if backup.exists():
            os.replace(backup, final)
        raise


def _swap_back(final: Path) -> None:
    backup = _backup(final)
    shutil.rmtree(final, ignore_errors=True)
    if backup.exists():
        os.replace(backup, final)


def publish(staging: Path, final: Path,
            store: Callable[[Callable[[], None]], None] | None) -> None:
    """Move ``staging`` to ``final`` inside ``store(before_commit)``, or roll both back.

    ``store`` replaces the database rows in one transaction and calls its argument
    just before COMMIT; ``None`` (no database) publishes the folder alone.
    """
    try:
        if store is None:
            _swap_in(staging, final)
        else:
            store(lambda: _swap_in(staging, final))
    except BaseException:
        if staging.exists():  # never moved into place
            shutil.rmtree(staging, ignore_errors=True)
        else:  # moved into place, rows not committed: put the previous folder back
            _swap_back(final)
        raise
    shutil.rmtree(_backup(final), ignore_errors=True)


def _run_json(folder: Path) -> dict[str, Any] | None:
    try:
        return json.loads((folder / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _same_run(stored: dict[str, Any] | None, row: dict[str, Any] | None) -> bool:
    if stored is None or row is None:
        return False
    when = row.get("processed_utc")
    if isinstance(when, _dt.datetime):
        when = when.isoformat(timespec="seconds")
    return (str(when) == str(stored.get("processed_utc"))
            and row.get("config_toml") == stored.get("config_toml")
            and row.get("message") == stored.get("message"))


def recover(out_dir: Path, run_row: Callable[[str], dict[str, Any] | None] | None) -> list[str]:
    """Settle folders left by a killed run (see the module docstring); what was done."""
    done: list[str] = []
    if not out_dir.is_dir():
        return done
    for leftover in sorted(out_dir.glob(f"{STAGING_PREFIX}*")):
        shutil.rmtree(leftover, ignore_errors=True)
        done.append(f"removed unpublished {leftover.name}")
    for backup in sorted(out_dir.glob(f"{BACKUP_PREFIX}*")):
        final = out_dir / backup.name.removeprefix(BACKUP_PREFIX)
        stored = _run_json(final) if final.is_dir() else None
        committed = final.is_dir() if run_row is None else (
            stored is not None and _same_run(stored, run_row(stored.get("recording_id", ""))))
        if committed:
            shutil.rmtree(backup, ignore_errors=True)
            done.append(f"kept {final.name} (its rows were committed)")
        else:
            with contextlib.suppress(FileNotFoundError):
                shutil.rmtree(final)
            os.replace(backup, final)
            done.append(f"restored {final.name} (the new rows were never committed)")
    return done
