"""DistanceFields.node_paths: the coarse paths of one start to many goals."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gridmap.coarse import CoarseGraph
from gridmap.distance import DistanceFields

RES = 0.1


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10**6), k=st.integers(1, 4))
def test_node_paths_equal_one_node_path_per_goal(seed: int, k: int) -> None:
    """Per start, node_paths equals the predecessor chains of the all-starts costing."""
    rng = np.random.default_rng(seed)
    passable = rng.random((24, 30)) < 0.75
    free = np.argwhere(passable)
    if len(free) < 2:
        return
    graph = CoarseGraph(passable.shape[0], passable.shape[1], k, RES)
    graph.update(passable)
    picks = free[rng.choice(len(free), size=min(len(free), 12), replace=False)]
    starts = [(int(x), int(y)) for y, x in picks[:3]]
    goals = [(int(x), int(y)) for y, x in picks[3:]]
    fields = DistanceFields(graph, [*starts, None])
    costs, best = fields._best(goals)  # every start at once: the oracle
    for start in range(len(starts) + 1):
        expected: list[list[int] | None] = []
        for i in range(len(goals)):
            if not np.isfinite(costs[start, i]):
                expected.append(None)
                continue
            chain, node = [], int(best[start, i])
            while node < graph.nodes:  # up to the start's virtual source
                chain.append(node)
                node = int(fields.predecessors[start, node])
            expected.append(chain[::-1])
        assert fields.node_paths(start, goals) == expected
