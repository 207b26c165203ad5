"""The integrators' output buffer (railldv.dynamics.outputs): reused only once let go.

A buffer handed to a new pass while an earlier run still holds it would overwrite that
run's results; these tests hold arrays alive and check that nothing is shared, and drop
them and check that the memory is reused (the point of the module).
"""

from __future__ import annotations

import numpy as np

from railldv.config import load_config
from railldv.dynamics import outputs
from railldv.dynamics.outputs import MAX_KEPT_BYTES, output_arrays
from railldv.dynamics.simulate import simulate_track

SHAPES = [(50,), (50,), (50, 7), (50,)]


def _address(arrays: list[np.ndarray]) -> int:
    return arrays[0].__array_interface__["data"][0]


def test_arrays_have_their_shapes_and_do_not_overlap():
    arrays = output_arrays(SHAPES)
    assert [a.shape for a in arrays] == SHAPES
    assert all(a.flags.c_contiguous and a.dtype == np.float64 for a in arrays)
    for value, a in enumerate(arrays):
        a[...] = value
    for value, a in enumerate(arrays):
        assert (a == value).all()


def test_a_buffer_is_reused_only_when_no_array_of_it_is_alive():
    first = output_arrays(SHAPES)
    address = _address(first)
    second = output_arrays(SHAPES)  # first still alive: fresh memory
    assert not any(np.shares_memory(a, b) for a in first for b in second)
    kept = second[2]  # one array keeps its whole buffer from reuse
    del first, second
    third = output_arrays(SHAPES)
    assert not any(np.shares_memory(kept, b) for b in third)
    assert _address(third) == address  # the previous pass held, the one before reused
    del third
    assert _address(output_arrays(SHAPES)) == address  # let go: the same memory again


def test_a_buffer_too_small_is_not_reused_and_one_too_large_is_not_kept():
    address = _address(output_arrays(SHAPES))
    assert _address(output_arrays([(2000,)])) != address  # (the kept buffer is still alive)
    output_arrays([(MAX_KEPT_BYTES // 8 + 1,)])
    assert all(buf.nbytes <= MAX_KEPT_BYTES for buf in outputs._kept)


def test_a_held_run_keeps_its_results_through_later_passes():
    cfg = load_config("vtrack", {"simulation.x_end_m": 0.2})
    held = simulate_track(cfg, 20.0, seed=1)
    copy = {name: getattr(held, name).copy() for name in ("contact_force", "sleeper_velocity")}
    for seed in (2, 3):
        simulate_track(cfg, 20.0, seed=seed)
    for name, values in copy.items():
        np.testing.assert_array_equal(getattr(held, name), values)


def test_one_live_view_keeps_its_buffer_from_reuse():
    (alive,) = output_arrays([(5000,)])  # the only kept buffer of this size
    alive[...] = 1.0
    (other,) = output_arrays([(5000,)])
    other[...] = 2.0
    assert not np.shares_memory(alive, other) and (alive == 1.0).all()
