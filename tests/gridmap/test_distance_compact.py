"""DistanceFields on the compact graph: the same fields as Dijkstra on every id."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from hypothesis import given, settings
from hypothesis import strategies as st

from gridmap.coarse import CoarseGraph
from gridmap.distance import DistanceFields

RES = 0.1


class EveryId(DistanceFields):
    """The oracle: Dijkstra on the whole id space, spare and unexplored ids included."""

    def _kept_ids(self) -> npt.NDArray[np.int64]:
        return np.arange(self.coarse.nodes)


def _graph(seed: int, k: int, updates: int) -> tuple[CoarseGraph, npt.NDArray[np.bool_]]:
    """A block graph brought through ``updates`` random local changes of a random grid."""
    rng = np.random.default_rng(seed)
    passable = rng.random((40, 70)) < 0.7
    graph = CoarseGraph(passable.shape[0], passable.shape[1], k, RES)
    graph.update(passable)
    for _ in range(updates):
        r, c = int(rng.integers(0, 30)), int(rng.integers(0, 60))
        passable[r : r + 10, c : c + 10] = rng.random((10, 10)) < 0.6
        graph.update(passable, [(slice(r, min(r + 10, 40)), slice(c, min(c + 10, 70)))])
    return graph, passable


def _starts(passable: npt.NDArray[np.bool_], seed: int) -> list[tuple[int, int] | None]:
    free = np.argwhere(passable)
    picks = free[np.random.default_rng(seed).choice(len(free), size=3, replace=False)]
    return [*((int(x), int(y)) for y, x in picks), None]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10**6), k=st.integers(1, 5), updates=st.integers(0, 4))
def test_compact_fields_equal_every_id_fields(seed: int, k: int, updates: int) -> None:
    """Distances and predecessors are bit for bit those of Dijkstra on every id."""
    graph, passable = _graph(seed, k, updates)
    starts = _starts(passable, seed)
    fields, oracle = DistanceFields(graph, starts), EveryId(graph, starts)
    assert np.array_equal(fields.distances, oracle.distances)
    assert np.array_equal(fields.predecessors, oracle.predecessors)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10**6), k=st.integers(1, 5), updates=st.integers(0, 4))
def test_compact_costs_and_paths_equal_every_id_ones(seed: int, k: int, updates: int) -> None:
    """Costs and node paths to random cells are those of Dijkstra on every id."""
    graph, passable = _graph(seed, k, updates)
    starts = _starts(passable, seed)
    rng = np.random.default_rng(seed + 1)
    goals = [(int(x), int(y)) for y, x in rng.integers(0, (40, 70), size=(25, 2))]
    fields, oracle = DistanceFields(graph, starts), EveryId(graph, starts)
    assert fields.costs(goals).tobytes() == oracle.costs(goals).tobytes()
    for row in range(len(starts)):
        assert fields.node_paths(row, goals) == oracle.node_paths(row, goals)


def test_nodes_are_the_only_ids_with_edges() -> None:
    """Every edge of an updated graph joins two ids that are nodes (what compaction keeps)."""
    graph, _ = _graph(7, 3, 6)
    counts, targets, _ = graph.adjacency()
    node = graph.node_block >= 0
    assert node[targets].all()
    assert node[counts > 0].all()
