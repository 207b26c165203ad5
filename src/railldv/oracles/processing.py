"""Monolithic reference path: the whole recording in memory, one task, spans cut from RAM.

:func:`process_recording_monolithic` reads every sampled channel once, whole,
and processes all sleepers as one block with spans cut from those arrays. It
exists to check the production path (blocked, any block size, spans read from
the file; :func:`railldv.processing.pipeline.process_recording`) against the
straightforward one (tests, ``railldv bench scale``). Its memory grows with the
recording's length; do not use it for real runs.
"""

from __future__ import annotations

import os
from typing import Any

from railldv.config import RailLdvConfig
from railldv.processing.blocks import process_block
from railldv.processing.options import ProcessOptions, resolve_options
from railldv.processing.pipeline import (
    RecordingResult,
    block_tasks,
    combine_blocks,
    prepare_recording,
    resolve_config,
)


def process_recording_monolithic(path: str | os.PathLike,
                                 config: RailLdvConfig | str | os.PathLike | None = None, *,
                                 options: ProcessOptions | dict[str, Any] | None = None,
                                 weighting: str | None = None) -> RecordingResult:
    """Per-sleeper results of ``path`` from whole in-memory channels (see module docstring)."""
    cfg = resolve_config(config)
    opts = resolve_options(options, weighting=weighting)
    prep = prepare_recording(path, cfg, opts)
    whole = opts.model_copy(update={"block_sleepers": max(1, prep.plan.n_sleepers)})
    blocks = block_tasks(prep, cfg, whole)
    results = [process_block(b, whole_channel=True) for b in blocks]
    return combine_blocks(prep, cfg, opts, results)
