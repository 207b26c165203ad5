"""Block checkpoints: resume a long recording where a killed run stopped.

With an output folder, every finished block of sleepers is saved to
``OUT/<folder>/.blocks/<key>.npz`` (atomically, by the worker that
computed it). The key hashes everything the block's result depends on: the
run key (configuration and processing options), the recording's fingerprint
and the block's own task (its sleepers, segment ranges, weights and
parameters). A re-run of the same recording with the same settings loads the
finished blocks instead of recomputing them, so an interrupted hour-long
recording resumes block by block; any change gives new keys and old files are
ignored. The folder is removed once the recording's outputs are written.

Warnings a block raises (in a worker process or not) are kept beside it in
``<key>.warnings.json`` and go into the recording's ``processing.json``
(:func:`block_warnings`), not to the worker's terminal.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from railldv.fileio import atomic_path, write_text_atomic
from railldv.processing.blocks import BlockResult, SleeperBlock, process_block
from railldv.runs.warning_log import captured_warnings, warning_lines

_ARRAYS = ("rms_vibration", "rms_noise", "vibration_se", "failed", "spectra", "dominant_hz",
           "body_uncovered")


@dataclass(frozen=True, eq=False)
class CheckpointedBlock:
    """A block task that saves its result to ``path`` and reuses it if present."""

    block: SleeperBlock
    path: str

    @property
    def n_sleepers(self) -> int:
        return self.block.n_sleepers


def block_key(block: SleeperBlock, run_key: str, fingerprint: str) -> str:
    """Hash of everything the block's result depends on."""
    digest = hashlib.sha256()
    digest.update(run_key.encode())
    digest.update(fingerprint.encode())
    for f in fields(block):
        value = getattr(block, f.name)
        if isinstance(value, np.ndarray):
            digest.update(np.ascontiguousarray(value).tobytes())
        elif f.name == "separation":
            digest.update(value.model_dump_json().encode())
        elif f.name != "path":
            digest.update(repr(value).encode())
    return digest.hexdigest()[:40]


def checkpointed(blocks: list[SleeperBlock], folder: Path, run_key: str,
                 fingerprint: str) -> list[CheckpointedBlock]:
    """Wrap ``blocks`` so that each saves to / loads from ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    return [CheckpointedBlock(b, str(folder / f"{block_key(b, run_key, fingerprint)}.npz"))
            for b in blocks]


def save_block(path: str | Path, result: BlockResult) -> None:
    """Write ``result`` atomically (arrays, plus the rest as JSON)."""
    rest = {k: v for k, v in asdict(result).items() if k not in _ARRAYS}
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, meta=np.array(json.dumps(rest)),
                 **{k: getattr(result, k) for k in _ARRAYS})


def load_block(path: str | Path) -> BlockResult | None:
    """The saved result, or None when missing or unreadable."""
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {k: data[k] for k in _ARRAYS}
    except (OSError, KeyError, ValueError):
        return None
    return BlockResult(**arrays, **meta)


def process_block_checkpointed(task: CheckpointedBlock) -> BlockResult:
    """:func:`process_block`, or the saved result of an earlier run (module level: picklable)."""
    saved = load_block(task.path) if Path(task.path).is_file() else None
    if saved is not None:
        return saved
    with captured_warnings() as caught:
        result = process_block(task.block)
    if caught:
        write_text_atomic(Path(task.path).with_suffix(".warnings.json"),
                          json.dumps(warning_lines(caught)))
    save_block(task.path, result)
    return result


def block_warnings(folder: Path) -> list[str]:
    """The warning lines the blocks in ``folder`` saved (see the module docstring)."""
    lines: list[str] = []
    for path in sorted(folder.glob("*.warnings.json")):
        try:
            lines.extend(str(line) for line in json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError, TypeError):
            continue
    return lines


def remove_checkpoints(folder: Path) -> None:
    """Delete the checkpoint folder (after the outputs are written)."""
    shutil.rmtree(folder, ignore_errors=True)
