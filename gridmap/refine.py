"""Fine paths from coarse ones: Dijkstra on the fine grid inside a corridor of blocks.

A coarse path (a chain of :class:`~gridmap.coarse.CoarseGraph` nodes) names the blocks a robot
crosses. The fine path is the shortest path of the fine 8-connected grid (no corner cutting,
the moves of :class:`gridmap.planning.GridPlanner`) through the passable cells of those blocks
and of the blocks around them. It uses only passable fine cells, so it is valid on the fine
map whatever the coarse graph approximated. Such a path always exists, because every coarse
edge stands for fine moves (see :mod:`gridmap.coarse`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from gridmap.coarse import CoarseGraph

__all__ = ["corridor_distances", "corridor_path"]

_NO_PREDECESSOR = -9999


def corridor_path(
    passable: npt.NDArray[np.bool_],
    coarse: CoarseGraph,
    nodes: Sequence[int],
    start: tuple[int, int],
    goal: tuple[int, int],
    *,
    grow_blocks: int = 1,
) -> list[tuple[int, int]] | None:
    """Shortest fine path ``start`` .. ``goal`` through the blocks of ``nodes`` grown by
    ``grow_blocks`` blocks on every side; None if the corridor holds none.

    ``start`` and ``goal`` must be passable cells; their blocks are in the corridor too.
    """
    width = passable.shape[1]
    flat = _corridor(passable, coarse, [list(nodes)], [start, goal], grow_blocks)
    source = _position(flat, start[1] * width + start[0])
    target = _position(flat, goal[1] * width + goal[0])
    if source < 0 or target < 0:
        return None
    graph = _fine_graph(passable, flat, coarse.resolution_m)
    distances, predecessors = dijkstra(
        graph, directed=True, indices=source, return_predecessors=True
    )
    if not math.isfinite(float(distances[target])):
        return None
    chain = [target]
    while chain[-1] != source:
        previous = int(predecessors[chain[-1]])
        if previous == _NO_PREDECESSOR:  # pragma: no cover - finite distance implies a chain
            return None
        chain.append(previous)
    cells = flat[np.array(chain[::-1])]
    return [(int(c % width), int(c // width)) for c in cells]


def corridor_distances(
    passable: npt.NDArray[np.bool_],
    coarse: CoarseGraph,
    node_paths: Sequence[Sequence[int]],
    start: tuple[int, int],
    goals: Sequence[tuple[int, int]],
) -> npt.NDArray[np.float64]:
    """Fine shortest-path lengths (m) from ``start`` to each goal inside the union of the
    corridors of ``node_paths`` (one per goal); ``inf`` where the union holds no path.

    Each length is that of a valid fine path, so at least the exact distance; one Dijkstra
    serves every goal.
    """
    width = passable.shape[1]
    result = np.full(len(goals), np.inf)
    flat = _corridor(passable, coarse, node_paths, [start, *goals], 1)
    source = _position(flat, start[1] * width + start[0])
    if source < 0 or not goals:
        return result
    graph = _fine_graph(passable, flat, coarse.resolution_m)
    distances = np.asarray(dijkstra(graph, directed=True, indices=source))
    for i, (gx, gy) in enumerate(goals):
        at = _position(flat, gy * width + gx)
        if at >= 0:
            result[i] = float(distances[at])
    return result


def _corridor(
    passable: npt.NDArray[np.bool_],
    coarse: CoarseGraph,
    node_paths: Sequence[Sequence[int]],
    cells: Sequence[tuple[int, int]],
    grow_blocks: int,
) -> npt.NDArray[np.int64]:
    """Sorted flat indices of the passable cells of the blocks of the nodes and cells,
    grown by ``grow_blocks`` blocks."""
    height, width = passable.shape
    k = coarse.k
    parts = [np.asarray(list(p), dtype=np.int64) for p in node_paths]
    nodes = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
    blocks = coarse.block_of(nodes)
    by = np.concatenate([blocks // coarse.bx_count, [c[1] // k for c in cells]]).astype(np.int64)
    bx = np.concatenate([blocks % coarse.bx_count, [c[0] // k for c in cells]]).astype(np.int64)
    grow = np.arange(-grow_blocks, grow_blocks + 1)
    gy = (by[:, None, None] + grow[None, :, None]).repeat(grow.size, axis=2).reshape(-1)
    gx = (bx[:, None, None] + grow[None, None, :]).repeat(grow.size, axis=1).reshape(-1)
    inside = (gy >= 0) & (gy < coarse.by_count) & (gx >= 0) & (gx < coarse.bx_count)
    chosen = np.unique(gy[inside] * coarse.bx_count + gx[inside])
    oy, ox = np.divmod(np.arange(k * k), k)
    iy = ((chosen // coarse.bx_count)[:, None] * k + oy[None, :]).reshape(-1)
    ix = ((chosen % coarse.bx_count)[:, None] * k + ox[None, :]).reshape(-1)
    on_grid = (iy < height) & (ix < width)
    iy, ix = iy[on_grid], ix[on_grid]
    keep = passable[iy, ix]
    result: npt.NDArray[np.int64] = np.sort(iy[keep] * width + ix[keep])
    return result


def _position(flat: npt.NDArray[np.int64], value: int) -> int:
    """Index of ``value`` in the sorted ``flat``, -1 if absent."""
    pos = int(np.searchsorted(flat, value))
    return pos if pos < flat.size and int(flat[pos]) == value else -1


def _fine_graph(
    passable: npt.NDArray[np.bool_], flat: npt.NDArray[np.int64], resolution_m: float
) -> csr_array:
    """8-connected graph (no corner cutting) of the cells ``flat`` (sorted flat indices).

    Built row by row in CSR form: a cell's neighbours, taken in the order of their flat
    offsets (``-w-1, -w, -w+1, -1, +1, w-1, w, w+1``), come in increasing position, so the
    rows are already what a COO-to-CSR conversion would sort them into.
    """
    height, width = passable.shape
    n = flat.size
    iy, ix = np.divmod(flat, width)
    diagonal = resolution_m * math.sqrt(2.0)
    # Neighbour positions per cell and direction (-1: none), directions by flat offset.
    table = np.full((n, 8), -1, dtype=np.int64)
    straight = resolution_m
    weight = np.array(
        [diagonal, straight, diagonal, straight, straight, diagonal, straight, diagonal]
    )
    # Forward moves (the offset's direction) and the slot of the reverse move.
    for slot, back, (dx, dy) in ((4, 3, (1, 0)), (6, 1, (0, 1)), (7, 0, (1, 1)), (5, 2, (-1, 1))):
        jx, jy = ix + dx, iy + dy
        ok = (jx >= 0) & (jx < width) & (jy < height)
        if dx and dy:
            # The fine planner's rule: both cells the diagonal brushes must be passable.
            ok[ok] &= passable[iy[ok], jx[ok]] & passable[jy[ok], ix[ok]]
        wanted = jy * width + jx
        pos = np.searchsorted(flat, wanted)
        ok &= pos < n
        ok[ok] &= flat[pos[ok]] == wanted[ok]
        src, dst = np.flatnonzero(ok), pos[ok]
        table[src, slot] = dst
        table[dst, back] = src
    present = table >= 0
    indptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(present.sum(axis=1), out=indptr[1:])
    data = np.broadcast_to(weight, table.shape)[present]
    return csr_array((data, table[present].astype(np.int32), indptr), shape=(n, n))
