"""Distance fields on the coarse graph: from every robot at once, reused for every goal.

One call of scipy's compiled Dijkstra (``scipy.sparse.csgraph.dijkstra``) computes the
distance from each start cell to every coarse node. A start cell is joined to its own node
and that node's neighbours by straight segments (a virtual source row appended to the
graph), and a goal cell is reached the same way from its node and its node's neighbours, so
a cost measures from the robot's cell to the goal's cell, not from block centre to block
centre. Segments are measured as the fine grid measures them
(:func:`gridmap.coarse_cells.fine_metric`). The measured choice among compiled distance fields
(csgraph, scikit-image's ``graph.MCP``, scikit-fmm) is in ``docs/planning.md``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from gridmap.coarse import CoarseGraph
from gridmap.coarse_cells import fine_metric
from gridmap.errors import PlanningError

__all__ = ["DistanceFields"]

_NO_PREDECESSOR = -9999  # scipy.sparse.csgraph's marker for "no predecessor"


class DistanceFields:
    """Shortest coarse-graph distances (metres) from several start cells (see
    :attr:`distances`)."""

    def __init__(self, coarse: CoarseGraph, starts: Sequence[tuple[int, int] | None]) -> None:
        """Run Dijkstra from every start cell ``(ix, iy)`` (None: no start, all ``inf``).

        Raises:
            PlanningError: a start cell is off the grid.
        """
        self.coarse = coarse
        self.starts = list(starts)
        self._candidates: list[npt.NDArray[np.int64]] = []
        rows: list[npt.NDArray[np.int64]] = []
        weights: list[npt.NDArray[np.float64]] = []
        for start in self.starts:
            candidates = np.empty(0, dtype=np.int64)
            if start is not None:
                ix, iy = self._check(start)
                node = int(coarse.node_of(np.array([ix]), np.array([iy]))[0])
                if node >= 0:
                    candidates = np.concatenate([[node], coarse.neighbours(node)])
            self._candidates.append(candidates)
            rows.append(candidates)
            weights.append(self._segment_m(candidates, start))
        self._compact(rows, weights)
        if not self.starts:
            self._dist = np.full((0, self._size + 1), np.inf)
            self._pred = np.zeros((0, self._size + 1), dtype=np.int32)
            return
        m = self._used.size
        distances, predecessors = dijkstra(
            self._compact_graph,
            directed=True,
            indices=np.arange(m, m + len(self.starts)),
            return_predecessors=True,
        )
        #: Distances by compact index (the last column: the ids left out).
        self._dist = np.asarray(distances, dtype=np.float64).reshape(len(self.starts), -1)
        self._pred = np.asarray(predecessors, dtype=np.int32).reshape(len(self.starts), -1)

    def _compact(
        self, rows: Sequence[npt.NDArray[np.int64]], weights: Sequence[npt.NDArray[np.float64]]
    ) -> None:
        """The graph with the starts' virtual rows, on the ids that have an edge or a node.

        scipy's Dijkstra sets up every id of its graph for every start; most ids of the
        block graph are spare or unexplored. Left out, they change nothing else: the same
        rows in the same order make the same heap operations, so the same distances and
        predecessors (tests/gridmap/test_distance_compact.py compares with the full graph).
        """
        coarse = self.coarse
        n = coarse.nodes
        counts, indices, data = coarse.adjacency()
        extra = np.array([r.size for r in rows], dtype=np.int64)
        #: Full-id adjacency with the virtual rows (the neighbours of goal nodes).
        self._indptr = np.zeros(n + len(rows) + 1, dtype=np.int64)
        np.cumsum(counts, out=self._indptr[1 : n + 1])
        self._indptr[n + 1 :] = self._indptr[n] + np.cumsum(extra)
        self._indices = np.concatenate([indices, *(r.astype(np.int32) for r in rows)])
        used = self._kept_ids()
        m, size = used.size, used.size + len(rows)
        self._used = used
        self._size = size
        #: Compact index of every full id (virtual sources after the nodes); the others go
        #: to ``size``, a node without edges (its distance stays inf).
        self._lookup = np.full(n + len(rows), size, dtype=np.int32)
        self._lookup[used] = np.arange(m, dtype=np.int32)
        self._lookup[n:] = np.arange(m, size, dtype=np.int32)
        indptr = np.zeros(size + 2, dtype=np.int32)
        np.cumsum(counts[used], out=indptr[1 : m + 1])
        indptr[m + 1 : size + 1] = indptr[m] + np.cumsum(extra)
        indptr[size + 1] = indptr[size]
        self._compact_graph = csr_array(
            (np.concatenate([data, *weights]), self._lookup[self._indices], indptr),
            shape=(size + 1, size + 1),
        )

    def _kept_ids(self) -> npt.NDArray[np.int64]:
        """The ids Dijkstra sees, increasing (the order breaks its ties): the nodes. Every
        edge joins two nodes (parts of blocks), so the other ids have no edge."""
        return np.flatnonzero(self.coarse.node_block >= 0)

    @property
    def distances(self) -> npt.NDArray[np.float64]:
        """``(starts, nodes + starts)`` distances; a row of ``inf`` for a start that is None
        or not passable."""
        result = np.full((len(self.starts), self.coarse.nodes + len(self.starts)), np.inf)
        result[:, self._ids()] = self._dist[:, :-1]
        return result

    @property
    def predecessors(self) -> npt.NDArray[np.int32]:
        """``(starts, nodes + starts)`` predecessor ids (-9999: none)."""
        ids = self._ids()
        result = np.full(
            (len(self.starts), self.coarse.nodes + len(self.starts)), _NO_PREDECESSOR, np.int32
        )
        pred = self._pred[:, :-1]
        result[:, ids] = np.where(pred >= 0, ids[np.maximum(pred, 0)], pred)
        return result

    def _ids(self) -> npt.NDArray[np.int64]:
        """Full id of every compact index."""
        n = self.coarse.nodes
        return np.concatenate([self._used, np.arange(n, n + len(self.starts))])

    def costs(self, goals: Sequence[tuple[int, int]]) -> npt.NDArray[np.float64]:
        """``(starts, goals)`` path costs in metres; ``inf`` where a goal is not reachable."""
        costs, _ = self._best(goals)
        return costs

    def node_path(self, start: int, goal: tuple[int, int]) -> list[int] | None:
        """Coarse nodes from start number ``start`` to ``goal``; None when unreachable."""
        return self.node_paths(start, [goal])[0]

    def node_paths(self, start: int, goals: Sequence[tuple[int, int]]) -> list[list[int] | None]:
        """Coarse nodes from start number ``start`` to each goal (None: unreachable), the
        goals' costs measured for that start alone."""
        costs, best = self._best(goals, rows=(start,))
        m, used = self._used.size, self._used
        predecessors = self._pred[start]
        result: list[list[int] | None] = []
        for i, goal in enumerate(goals):
            if not np.isfinite(costs[start, i]):
                result.append(None)
                continue
            node = int(self._lookup[best[start, i]])
            chain: list[int] = []
            while node < m:  # the virtual sources come after the graph's nodes
                chain.append(node)
                node = int(predecessors[node])
                if node == _NO_PREDECESSOR:  # pragma: no cover - finite distance: a chain
                    raise PlanningError(f"broken predecessor chain to {goal}")
            result.append(used[chain[::-1]].tolist())
        return result

    # -- helpers --------------------------------------------------------------------------

    def _best(
        self, goals: Sequence[tuple[int, int]], rows: Sequence[int] | None = None
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
        """Costs and, per start and goal, the node the goal is reached from (-1: none);
        only for the start numbers ``rows`` if given (the other rows stay ``inf`` / -1)."""
        coarse = self.coarse
        count = len(goals)
        costs = np.full((len(self.starts), count), np.inf)
        best = np.full((len(self.starts), count), -1, dtype=np.int64)
        if count == 0 or not self.starts:
            return costs, best
        cells = np.array([self._check(g) for g in goals], dtype=np.int64)
        gx, gy = cells[:, 0], cells[:, 1]
        node = coarse.node_of(gx, gy)
        ok = node >= 0
        cand = self._candidates_of(node)
        present = cand >= 0
        safe = np.where(present, cand, 0)
        res = coarse.resolution_m
        leg = res * fine_metric(
            coarse.centroid_x[safe] - gx[:, None],
            coarse.centroid_y[safe] - gy[:, None],
            coarse.thick[safe],
        )
        leg[~present] = np.inf
        for row in range(len(self.starts)) if rows is None else rows:
            total = self._dist[row][self._lookup[safe]] + leg
            pick = np.argmin(total, axis=1)
            costs[row] = total[np.arange(count), pick]
            best[row] = np.where(np.isfinite(costs[row]), safe[np.arange(count), pick], -1)
            start = self.starts[row]
            near = np.isin(node, self._candidates[row]) & ok
            if start is not None and near.any():
                # A goal next to the start: the straight segment, not a detour via a centroid.
                direct = res * fine_metric(gx - start[0], gy - start[1], coarse.thick[node])
                closer = near & (direct < costs[row])
                costs[row, closer] = direct[closer]
        return costs, best

    def _candidates_of(self, node: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
        """Per goal node: itself, then its neighbours, padded with -1 (a row of -1 for -1)."""
        indptr, indices = self._indptr, self._indices
        ok = node >= 0
        safe = np.where(ok, node, 0)
        degree = np.where(ok, indptr[safe + 1] - indptr[safe], 0)
        width = 1 + int(degree.max(initial=0))
        cand = np.full((node.size, width), -1, dtype=np.int64)
        cand[ok, 0] = node[ok]
        row = np.repeat(np.arange(node.size), degree)
        col = np.arange(row.size) - np.repeat(np.cumsum(degree) - degree, degree)
        cand[row, 1 + col] = indices[np.repeat(indptr[safe], degree) + col]
        return cand

    def _segment_m(
        self, nodes: npt.NDArray[np.int64], start: tuple[int, int] | None
    ) -> npt.NDArray[np.float64]:
        if start is None or nodes.size == 0:
            return np.empty(0)
        coarse = self.coarse
        weight = coarse.resolution_m * fine_metric(
            coarse.centroid_x[nodes] - start[0],
            coarse.centroid_y[nodes] - start[1],
            coarse.thick[nodes],
        )
        result: npt.NDArray[np.float64] = np.maximum(weight, 1e-9 * coarse.resolution_m)
        return result

    def _check(self, cell: tuple[int, int]) -> tuple[int, int]:
        ix, iy = int(cell[0]), int(cell[1])
        if not (0 <= ix < self.coarse.width and 0 <= iy < self.coarse.height):
            raise PlanningError(
                f"cell {cell} is off the {self.coarse.width} x {self.coarse.height} grid"
            )
        return ix, iy
