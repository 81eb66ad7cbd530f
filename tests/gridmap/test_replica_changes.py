"""The writer's deltas of a changing grid, and the replica's flag for a known cell."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from hypothesis import given, settings
from hypothesis import strategies as st

from gridmap.replica import MapReplica, MapWriter
from protocol.grid import UNKNOWN, GridGeometry
from protocol.messages import MapDelta

VALUES = np.array([-1, 0, 100], dtype=np.int8)


def _pair(seed: int, size: int, changes: int) -> tuple[npt.NDArray[np.int8], npt.NDArray[np.int8]]:
    rng = np.random.default_rng(seed)
    old = VALUES[rng.integers(0, 3, size)]
    new = old.copy()
    at = rng.integers(0, size, changes)
    new[at] = VALUES[rng.integers(0, 3, changes)]
    return new, old


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6))
def test_a_writers_deltas_carry_exactly_the_changed_cells(seed: int, rounds: int) -> None:
    """Each delta holds every cell that differs from what was sent, with its new value."""
    geo = GridGeometry(width=37, height=23, resolution_m=0.1)
    writer = MapWriter("ugv1", 0, geo)
    rng = np.random.default_rng(seed)
    grid = np.full(geo.size, UNKNOWN, dtype=np.int8)
    for _ in range(rounds):
        sent = grid.copy()
        at = rng.integers(0, geo.size, int(rng.integers(0, 200)))
        grid[at] = np.maximum(grid[at], VALUES[rng.integers(0, 3, at.size)])
        delta = writer.delta(grid)
        want = np.flatnonzero(grid != sent)
        np.testing.assert_array_equal(delta.indices, want.astype(np.uint32))
        np.testing.assert_array_equal(delta.values, grid[want])


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 5))
def test_any_known_says_whether_a_cell_is_known(seed: int, offers: int) -> None:
    """The replica's flag equals reading its grid for a cell other than UNKNOWN."""
    geo = GridGeometry(width=9, height=7, resolution_m=0.1)
    replica = MapReplica(geo)
    rng = np.random.default_rng(seed)
    assert not replica.any_known
    for seq in range(offers):
        idx = np.flatnonzero(rng.random(geo.size) < 0.1).astype(np.uint32)
        values = np.where(rng.random(idx.size) < 0.8, UNKNOWN, VALUES[rng.integers(0, 3, idx.size)])
        delta = MapDelta(agent_id="ugv1", epoch=0, seq=seq, layer="floor", geometry=geo,
                         indices=idx, values=values.astype(np.int8))  # fmt: skip
        replica.offer(delta)
        assert replica.any_known == bool((replica.cells != UNKNOWN).any())
