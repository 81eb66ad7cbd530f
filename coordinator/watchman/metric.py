"""Visibility graph, metric completion and the watchman GTSP (thesis §2.4 steps 1–2).

Step 1: a graph whose nodes are the viewpoints (plus depots and the environment's routing
points, e.g. obstacle corners, so that shortest paths bend where they must); an edge joins
two nodes that see each other, with Euclidean cost. Step 2: the metric completion (all-pairs
shortest paths), then viewpoints that see no target are dropped as GTSP vertices (they stay
usable as intermediate points of a path).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.csgraph import csgraph_from_dense, shortest_path

from coordinator.errors import WatchmanError
from coordinator.watchman.environment import XY
from coordinator.watchman.gtsp import DepotCosts, GtspInstance, Pairing
from coordinator.watchman.problem import DepotMode, InspectionProblem


@dataclass(frozen=True, slots=True, kw_only=True)
class MetricGraph:
    """All-pairs shortest paths between graph nodes, with predecessors for the paths."""

    points: tuple[XY, ...]
    distance: NDArray[np.float64]
    predecessors: NDArray[np.int32]

    def path(self, a: int, b: int) -> list[int]:
        """Node indices of a shortest path from ``a`` to ``b`` (both included)."""
        out = [b]
        while out[-1] != a:
            prev = int(self.predecessors[a, out[-1]])
            if prev < 0:
                raise WatchmanError(f"no path from node {a} to node {b}")
            out.append(prev)
        return out[::-1]


def metric_completion(free: Callable[[XY, XY], bool], points: list[XY]) -> MetricGraph:
    """Visibility graph over ``points`` and its all-pairs shortest paths.

    Args:
        free: whether the straight segment between two points is unobstructed.
        points: graph nodes.
    """
    n = len(points)
    xy = np.asarray(points, dtype=np.float64).reshape(n, 2)
    w = np.full((n, n), np.inf)
    for a in range(n):
        for b in range(a + 1, n):
            if free(points[a], points[b]):
                w[a, b] = w[b, a] = float(np.hypot(*(xy[a] - xy[b])))
    # inf marks "no edge", so zero-length edges between coincident points (a robot whose
    # start and finish depot are one place) stay edges of length 0. A dense matrix would
    # treat them as missing and send an idle robot on a detour.
    graph = csgraph_from_dense(w, null_value=np.inf)
    dist, pred = shortest_path(graph, method="D", directed=False, return_predecessors=True)
    return MetricGraph(points=tuple(points), distance=dist, predecessors=pred.astype(np.int32))


@dataclass(frozen=True, slots=True, kw_only=True)
class WatchmanGtsp:
    """A watchman problem reduced to a GTSP, with the maps back to the problem.

    Attributes:
        instance: the multi-robot GTSP (vertices = useful viewpoints).
        viewpoint_of: problem viewpoint index of each GTSP vertex.
        graph: the metric graph; nodes are viewpoints, then starts, finishes, routing points.
        start_nodes: graph node of each robot's start depot.
        finish_nodes: graph node of each finish depot.
        targets_of: targets seen from each GTSP vertex.
    """

    instance: GtspInstance
    viewpoint_of: tuple[int, ...]
    graph: MetricGraph
    start_nodes: tuple[int, ...]
    finish_nodes: tuple[int, ...]
    targets_of: tuple[tuple[int, ...], ...]


def reduce_to_gtsp(problem: InspectionProblem, robots: int, mode: DepotMode) -> WatchmanGtsp:
    """Thesis §2.4 steps 1–2: clusters ``C_i`` and the metric-completed cost matrices."""
    starts, finishes = problem.depot_layout(robots, mode)
    vis = problem.visibility()
    nv = len(problem.viewpoints)
    points: list[XY] = [v.xy for v in problem.viewpoints]
    start_nodes = tuple(range(nv, nv + robots))
    finish_nodes = tuple(range(nv + robots, nv + 2 * robots))
    points += starts + finishes + list(problem.environment.routing_points())
    graph = metric_completion(problem.environment.segment_free, points)
    useful = [j for j in range(nv) if vis[j].any()]  # step 2: drop viewpoints seeing nothing
    d = graph.distance
    for j in useful:
        for s in start_nodes:
            if not (math.isfinite(d[s, j]) and math.isfinite(d[j, s])):
                raise WatchmanError(
                    f"viewpoint {j} cannot be reached from the depot at {points[s]}; "
                    "the free space is disconnected or needs more viewpoints to route through"
                )
        for f in finish_nodes:
            if not math.isfinite(d[j, f]):
                raise WatchmanError(f"the finish depot at {points[f]} is unreachable")
    for s in start_nodes:
        for f in finish_nodes:
            if not math.isfinite(d[s, f]):
                raise WatchmanError(f"depot at {points[s]} cannot reach depot at {points[f]}")
    idx = np.asarray(useful)
    col = {j: k for k, j in enumerate(useful)}
    clusters = tuple(
        tuple(col[j] for j in useful if vis[j, i]) for i in range(len(problem.targets))
    )
    pairing = Pairing.FIXED if mode is DepotMode.OWN and robots > 1 else Pairing.FREE
    instance = GtspInstance(
        distance=d[np.ix_(idx, idx)].copy(),
        clusters=clusters,
        depots=DepotCosts(
            start=d[np.ix_(np.asarray(start_nodes), idx)].copy(),
            finish=d[np.ix_(idx, np.asarray(finish_nodes))].copy(),
            direct=d[np.ix_(np.asarray(start_nodes), np.asarray(finish_nodes))].copy(),
        ),
        pairing=pairing,
    )
    return WatchmanGtsp(
        instance=instance,
        viewpoint_of=tuple(useful),
        graph=graph,
        start_nodes=start_nodes,
        finish_nodes=finish_nodes,
        targets_of=tuple(tuple(int(i) for i in np.flatnonzero(vis[j])) for j in useful),
    )
