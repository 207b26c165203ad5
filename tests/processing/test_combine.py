"""BlockCombiner: blocks in any order give the arrays of the blocks in task order."""

from __future__ import annotations

import numpy as np
import pytest
from _pipeline_data import LAB, built

from railldv.errors import InvalidParameterError
from railldv.oracles.processing import process_recording_monolithic
from railldv.processing.blocks import BlockResult, process_block
from railldv.processing.combine import MAX_RECORDING_MESSAGES, BlockCombiner
from railldv.processing.options import resolve_options
from railldv.processing.pipeline import (
    block_tasks,
    combine_blocks,
    prepare_recording,
    resolve_config,
)


def _block(first: int, n: int, messages: tuple[str, ...] = ()) -> BlockResult:
    rng = np.random.default_rng(first)
    return BlockResult(
        first_sleeper=first, rms_vibration=rng.random((n, 3)), rms_noise=rng.random((n, 3)),
        vibration_se=rng.random((n, 3)), failed=rng.random((n, 3)) > 0.5,
        spectra=rng.random((n, 4)).astype(np.float32),
        dominant_hz=rng.random(n), body_uncovered=rng.random(n) > 0.5,
        trackside_rows=[{"sleeper": first}], n_failures=len(messages), messages=list(messages))


def test_blocks_in_any_order_equal_the_concatenation_in_task_order():
    blocks = [_block(0, 4, ("a0", "a1", "a2", "a3", "a4")), _block(4, 4),
              _block(8, 4, tuple(f"c{i}" for i in range(5))), _block(12, 2, ("d0",))]
    combiner = BlockCombiner(14, 3, 4)
    for b in (blocks[2], blocks[3], blocks[0], blocks[1]):  # as workers might finish
        combiner.add(b)
    combiner.check_complete()
    for name in ("rms_vibration", "rms_noise", "vibration_se", "failed", "spectra",
                 "dominant_hz", "body_uncovered"):
        expected = np.concatenate([getattr(b, name) for b in blocks])
        got = getattr(combiner, name)
        assert got.dtype == expected.dtype and np.array_equal(got, expected), name
    assert combiner.n_failures == 11
    # The first messages in sleeper order, whatever order the blocks came in.
    assert combiner.messages == tuple(m for b in blocks for m in b.messages)[
        :MAX_RECORDING_MESSAGES]
    assert sorted(r["sleeper"] for r in combiner.trackside_rows) == [0, 4, 8, 12]


def test_a_block_twice_or_a_missing_block_is_an_error():
    combiner = BlockCombiner(8, 3, 4)
    combiner.add(_block(0, 4))
    with pytest.raises(InvalidParameterError, match="added twice"):
        combiner.add(_block(0, 4))
    with pytest.raises(InvalidParameterError, match="outside"):
        combiner.add(_block(6, 4))
    with pytest.raises(InvalidParameterError, match="sleeper 4"):
        combiner.check_complete()


def test_shuffled_blocks_give_the_monolithic_tables(tmp_path):
    # The lab recording has trackside accelerometers: the trackside rows too.
    path = built(LAB, tmp_path)[0]
    cfg, opts = resolve_config("vtrack-lab"), resolve_options({"block_sleepers": 3})
    reference = process_recording_monolithic(path, cfg, options=opts)
    prep = prepare_recording(path, cfg, opts)
    results = [process_block(t) for t in block_tasks(prep, cfg, opts)]
    assert len(results) > 3
    blocked = combine_blocks(prep, cfg, opts, results[::-1])
    assert blocked.sleepers.equals(reference.sleepers)
    assert reference.trackside is not None and blocked.trackside.equals(reference.trackside)
    assert np.array_equal(blocked.spectra, reference.spectra, equal_nan=True)
    assert blocked.summary == reference.summary
