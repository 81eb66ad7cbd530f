"""Fusion of many senders' deltas (the coordinator's replica): exact, order-independent,
idempotent, per-sender ordered."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gridmap.errors import MapMismatchError
from gridmap.replica import MapReplica
from protocol.grid import UNKNOWN, GridGeometry
from protocol.messages import MapDelta

GEO = GridGeometry(width=12, height=9, resolution_m=0.1)


def _delta(
    agent: str, seq: int, cells: dict[int, int], *, epoch: int = 1, snapshot: bool = False
) -> MapDelta:
    idx = np.array(sorted(cells), dtype=np.uint32)
    values = np.array([cells[i] for i in sorted(cells)], dtype=np.int8)
    return MapDelta(
        agent_id=agent,
        epoch=epoch,
        seq=seq,
        layer="floor",
        geometry=GEO,
        indices=idx,
        values=values,
        snapshot=snapshot,
    )


cell_sets = st.dictionaries(
    st.integers(0, GEO.size - 1), st.sampled_from([-1, 0, 100]), max_size=30
)


def _expected(deltas: list[MapDelta]) -> np.ndarray:
    flat = np.full(GEO.size, UNKNOWN, dtype=np.int8)
    for d in deltas:
        flat[d.indices] = np.maximum(flat[d.indices], d.values)
    return flat.reshape(GEO.height, GEO.width)


@settings(max_examples=60, deadline=None)
@given(
    per_agent=st.lists(st.lists(cell_sets, min_size=1, max_size=6), min_size=1, max_size=3),
    data=st.data(),
)
def test_fusion_is_exact_under_delay_duplication_and_reordering(
    per_agent: list[list[dict[int, int]]], data: st.DataObject
) -> None:
    """Any arrival order with duplicates gives the cell-wise join of every delta sent."""
    sent = [
        _delta(f"a{a}", s, cells)
        for a, seqs in enumerate(per_agent)
        for s, cells in enumerate(seqs)
    ]
    arrivals = sent + data.draw(st.lists(st.sampled_from(sent), max_size=10))
    order = data.draw(st.permutations(arrivals))
    fusion = MapReplica(GEO)
    for delta in order:
        fusion.offer(delta)
    np.testing.assert_array_equal(fusion.cells, _expected(sent))
    for a, seqs in enumerate(per_agent):
        assert fusion.fused_through(f"a{a}", 1) == len(seqs) - 1


def test_gap_holds_later_deltas_until_filled() -> None:
    """A delta after a missing one is held, not joined, and applied once the gap is filled."""
    fusion = MapReplica(GEO)
    assert fusion.offer(_delta("u", 0, {1: 0})) == "applied"
    assert fusion.offer(_delta("u", 2, {3: 100})) == "held"
    assert fusion.fused_through("u", 1) == 0
    assert int(fusion.cells.flat[3]) == UNKNOWN
    assert fusion.offer(_delta("u", 1, {2: 0})) == "applied"
    assert fusion.fused_through("u", 1) == 2
    assert int(fusion.cells.flat[3]) == 100


def test_snapshot_repairs_a_gap() -> None:
    """A snapshot at seq s fills everything up to s and releases held deltas after it."""
    fusion = MapReplica(GEO)
    fusion.offer(_delta("u", 0, {1: 0}))
    fusion.offer(_delta("u", 3, {5: 0}))
    assert fusion.offer(_delta("u", 2, {1: 0, 2: 0, 4: 100}, snapshot=True)) == "applied"
    assert fusion.fused_through("u", 1) == 3
    assert [int(v) for v in fusion.cells.flat[[1, 2, 4, 5]]] == [0, 0, 100, 0]


def test_duplicates_change_nothing() -> None:
    """Re-offering an applied delta is a duplicate and leaves the map as it was."""
    fusion = MapReplica(GEO)
    fusion.offer(_delta("u", 0, {1: 100}))
    before = fusion.cells.copy()
    assert fusion.offer(_delta("u", 0, {1: 100, 2: 0})) == "duplicate"
    np.testing.assert_array_equal(fusion.cells, before)


def test_restart_keeps_what_was_mapped() -> None:
    """A new epoch restarts numbering; cells from the old epoch stay; old epochs are stale."""
    fusion = MapReplica(GEO)
    fusion.offer(_delta("u", 0, {1: 0}, epoch=1))
    fusion.offer(_delta("u", 1, {2: 100}, epoch=1))
    assert fusion.offer(_delta("u", 0, {3: 0}, epoch=2)) == "applied"
    assert [int(v) for v in fusion.cells.flat[[1, 2, 3]]] == [0, 100, 0]
    assert fusion.offer(_delta("u", 5, {4: 0}, epoch=1)) == "stale"
    assert int(fusion.cells.flat[4]) == UNKNOWN


def test_foreign_grid_is_rejected_and_map_unchanged() -> None:
    """A delta on another grid raises MapMismatchError and changes no cell."""
    fusion = MapReplica(GEO)
    fusion.offer(_delta("u", 0, {1: 0}))
    other = GridGeometry(width=12, height=9, resolution_m=0.2)
    bad = MapDelta(
        agent_id="u",
        epoch=1,
        seq=1,
        layer="floor",
        geometry=other,
        indices=np.array([2], dtype=np.uint32),
        values=np.array([0], dtype=np.int8),
    )
    before = fusion.cells.copy()
    with pytest.raises(MapMismatchError):
        fusion.offer(bad)
    np.testing.assert_array_equal(fusion.cells, before)
    assert fusion.fused_through("u", 1) == 0
