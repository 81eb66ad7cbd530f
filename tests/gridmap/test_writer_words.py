"""The writer's word-wise change test against the cell-wise one; deltas own their cells."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gridmap.replica import MapWriter, changed_flat
from protocol.grid import UNKNOWN, GridGeometry


@settings(max_examples=100, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    size=st.integers(1, 300),
    changes=st.integers(0, 40),
)
def test_changed_flat_is_where_the_grids_differ(seed: int, size: int, changes: int) -> None:
    """Ascending uint32 indices of exactly the differing cells, any int8 values, any size."""
    rng = np.random.default_rng(seed)
    old = rng.integers(-128, 128, size).astype(np.int8)
    new = old.copy()
    at = rng.integers(0, size, changes)
    new[at] = rng.integers(-128, 128, changes).astype(np.int8)
    got = changed_flat(new, old)
    assert got.dtype == np.uint32
    assert got.tolist() == [i for i in range(size) if new[i] != old[i]]


def test_changed_flat_reads_a_strided_grid() -> None:
    """A non-contiguous grid (a column slice) is compared cell by cell all the same."""
    base = np.full((6, 10), UNKNOWN, dtype=np.int8)
    base[2, 4] = 0
    base[5, 9] = 100
    view = base[:, 4:]
    assert changed_flat(view.reshape(-1), np.full(view.size, UNKNOWN, dtype=np.int8)).tolist() == [
        2 * 6,
        5 * 6 + 5,
    ]


def test_a_delta_keeps_its_cells_when_the_grid_changes() -> None:
    """A delta's values and a snapshot's are copies: later writes to the grids leave them."""
    geo = GridGeometry(width=8, height=3, resolution_m=0.1)
    writer = MapWriter("ugv1", 0, geo)
    grid = np.full(geo.size, UNKNOWN, dtype=np.int8)
    grid[[3, 17]] = [0, 100]
    delta = writer.delta(grid)
    snapshot = writer.snapshot()
    grid[[3, 17]] = [100, 0]
    writer.delta(grid)
    assert delta.values.tolist() == [0, 100]
    assert snapshot is not None and snapshot.values.tolist() == [0, 100]
