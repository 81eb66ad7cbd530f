"""The coarse planning graph: blocks of fine cells, one node per connected piece of a block.

The fine passable grid (see :mod:`gridmap.traversability`) is cut into square blocks of
``block_cells`` x ``block_cells`` cells. A block that is passable throughout is one node; a
block that is passable only in parts gets one node per 4-connected part, so a passage one fine
cell wide still joins its two sides (requiring blocks to be passable throughout would close
every door narrower than about two blocks). Two nodes of side-by-side blocks are joined when
some pair of their fine cells across the shared side is passable; nodes of diagonal blocks
when the 2 x 2 fine cells at the shared corner are all passable (the fine planner's diagonal
without corner cutting). An edge weighs what the fine grid would measure between the two
nodes' centroids: the octile distance, or the Manhattan distance when a part is too thin
for a diagonal move (no passable 2 x 2 square in it). In open space the graph so measures
exactly what the fine 8-connected grid measures, with ``block_cells**2`` times fewer nodes.

Every edge stands for fine moves that exist, so a path on this graph contains a fine path
(:func:`gridmap.refine.refine_path` finds it): the graph connects exactly what the fine grid
connects. Each node keeps its out-edges in fixed slots (8 directions x parts of the
neighbour block), so an update rewrites the slots of the blocks around a change only and the
CSR matrix that scipy's Dijkstra reads is a compress of the slots, never a sort.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.sparse import csr_array

from gridmap.errors import PlanningError

__all__ = ["CoarseGraph", "block_cells_for", "fine_metric"]

Window = tuple[slice, slice]

_NO_EDGE = -1


def block_cells_for(cell_m: float, resolution_m: float) -> int:
    """Fine cells per block side for a wanted block size: the most cells that fit in
    ``cell_m``, at least 1.

    Raises:
        PlanningError: the size is not a finite number > 0.
    """
    if not (math.isfinite(cell_m) and cell_m > 0):
        raise PlanningError(f"planning_cell_m must be a finite number > 0, got {cell_m}")
    return max(1, math.floor(cell_m / resolution_m + 1e-9))


class CoarseGraph:
    """Nodes, centroids and the weighted adjacency (metres) of a changing passable grid.

    Node ids are part-major: node ``(part - 1) * blocks + block`` is the ``part``-th piece
    (1-based, in raster order of its first cell) of block ``block = by * bx_count + bx``, so a
    fully passable block is node ``block`` and ids stay put when other blocks change.
    """

    def __init__(self, height: int, width: int, block_cells: int, resolution_m: float) -> None:
        """An empty graph (nothing passable) for a ``height`` x ``width`` fine grid.

        Raises:
            PlanningError: a block size outside 1..64 or a bad resolution.
        """
        if not 1 <= block_cells <= 64:
            raise PlanningError(f"block_cells must be in 1..64, got {block_cells}")
        if not (math.isfinite(resolution_m) and resolution_m > 0):
            raise PlanningError(f"resolution_m must be a finite number > 0, got {resolution_m}")
        k = self.k = int(block_cells)
        self.resolution_m = float(resolution_m)
        self.height, self.width = int(height), int(width)
        self.by_count, self.bx_count = -(-self.height // k), -(-self.width // k)
        self.blocks = self.by_count * self.bx_count
        #: Part number of every fine cell, 0 where not passable, on the grid padded by one
        #: block of nothing all round (fine cell (ix, iy) is at [iy + k, ix + k]).
        self.part = np.zeros(((self.by_count + 2) * k, (self.bx_count + 2) * k), dtype=np.int16)
        self.parts_max = 1
        self._allocate(1)
        self._graph: csr_array | None = None

    # -- lookups --------------------------------------------------------------------------

    @property
    def nodes(self) -> int:
        """Size of the node id space (some ids are unused)."""
        return self.parts_max * self.blocks

    @property
    def cell_m(self) -> float:
        """Side of a block in metres."""
        return self.k * self.resolution_m

    @property
    def graph(self) -> csr_array:
        """The directed (symmetric) adjacency with weights in metres, ``nodes`` x ``nodes``."""
        if self._graph is None:
            self._graph = self._compress()
        return self._graph

    def node_of(
        self, ix: npt.NDArray[np.int64], iy: npt.NDArray[np.int64]
    ) -> npt.NDArray[np.int64]:
        """Node of each fine cell ``(ix, iy)``; -1 where the cell is not passable."""
        ix, iy = np.asarray(ix, dtype=np.int64), np.asarray(iy, dtype=np.int64)
        k = self.k
        part = self.part[iy + k, ix + k].astype(np.int64)
        block = (iy // k) * self.bx_count + ix // k
        result: npt.NDArray[np.int64] = np.where(part > 0, (part - 1) * self.blocks + block, -1)
        return result

    def block_of(self, nodes: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
        """Block id of each node."""
        result: npt.NDArray[np.int64] = np.asarray(nodes, dtype=np.int64) % self.blocks
        return result

    def neighbours(self, node: int) -> npt.NDArray[np.int64]:
        """Nodes joined to ``node`` by an edge."""
        row = self.target[node].reshape(-1)
        result: npt.NDArray[np.int64] = row[row >= 0].astype(np.int64)
        return result

    # -- updates --------------------------------------------------------------------------

    def update(
        self, passable: npt.NDArray[np.bool_], windows: Sequence[Window] | None = None
    ) -> None:
        """Bring the graph to ``passable``; only the fine ``windows`` may have changed.

        ``None`` means anything may have changed (everything is recomputed).

        Raises:
            PlanningError: the grid has another shape.
        """
        passable = np.asarray(passable)
        if passable.shape != (self.height, self.width) or passable.dtype != np.bool_:
            raise PlanningError(
                f"passable must be a {(self.height, self.width)} bool array, "
                f"got {passable.shape} {passable.dtype}"
            )
        if windows is None:
            windows = [(slice(0, self.height), slice(0, self.width))]
        k = self.k
        ranges = []
        for rows, cols in windows:
            by0, by1 = rows.start // k, -(-rows.stop // k)
            bx0, bx1 = cols.start // k, -(-cols.stop // k)
            if by1 <= by0 or bx1 <= bx0:
                continue
            fine = np.zeros(((by1 - by0) * k, (bx1 - bx0) * k), dtype=bool)
            src = passable[by0 * k : by1 * k, bx0 * k : bx1 * k]
            fine[: src.shape[0], : src.shape[1]] = src
            parts = self._label(fine)
            self.part[(by0 + 1) * k : (by1 + 1) * k, (bx0 + 1) * k : (bx1 + 1) * k] = parts
            ranges.append((by0, by1, bx0, bx1))
        if not ranges:
            return
        self._graph = None
        most = int(max(self.part[(a + 1) * k : (b + 1) * k, (c + 1) * k : (d + 1) * k].max()
                       for a, b, c, d in ranges))  # fmt: skip
        if most > self.parts_max:
            # Rare: a block with more pieces than any before; re-slot the whole graph.
            self._allocate(most)
            ranges = [(0, self.by_count, 0, self.bx_count)]
        for by0, by1, bx0, bx1 in ranges:
            self._centroids(by0, by1, bx0, bx1)
        for by0, by1, bx0, bx1 in ranges:
            # A block's out-edges depend on its neighbours' parts: redo one block around.
            self._slots(
                max(by0 - 1, 0), min(by1 + 1, self.by_count),
                max(bx0 - 1, 0), min(bx1 + 1, self.bx_count),
            )  # fmt: skip

    def _allocate(self, parts: int) -> None:
        self.parts_max = parts
        n = parts * self.blocks
        self.centroid_x = np.full(n, np.nan)
        self.centroid_y = np.full(n, np.nan)
        #: Whether a node's part holds a passable 2 x 2 square, i.e. allows diagonal moves.
        self.thick = np.zeros(n, dtype=bool)
        self.target = np.full((n, 8, parts), _NO_EDGE, dtype=np.int32)
        self.weight = np.zeros((n, 8, parts), dtype=np.float64)

    def _label(self, fine: npt.NDArray[np.bool_]) -> npt.NDArray[np.int16]:
        """Part numbers of a block-aligned window: 4-connected pieces of each block."""
        k = self.k
        rows, cols = fine.shape[0] // k, fine.shape[1] // k
        cells = fine.reshape(rows, k, cols, k)
        parts = fine.astype(np.int16)
        count = cells.sum(axis=(1, 3))
        pby, pbx = np.nonzero((count > 0) & (count < k * k))
        if pby.size:
            # Stack the partial blocks with an empty row between them and label them at once;
            # labels come in raster order, so a block's pieces have consecutive labels.
            stack = np.zeros((pby.size, k + 1, k), dtype=bool)
            stack[:, :k, :] = cells[pby, :, pbx, :]
            labels, _ = ndimage.label(stack.reshape(-1, k))
            flat = labels.reshape(pby.size, k + 1, k)[:, :k, :].reshape(pby.size, k * k)
            first = np.where(flat > 0, flat, np.iinfo(flat.dtype).max).min(axis=1)
            local = np.where(flat > 0, flat - first[:, None] + 1, 0).astype(np.int16)
            parts.reshape(rows, k, cols, k)[pby, :, pbx, :] = local.reshape(pby.size, k, k)
        return parts

    def _centroids(self, by0: int, by1: int, bx0: int, bx1: int) -> None:
        """Mean fine position ``(ix, iy)`` of the nodes of blocks ``[by0, by1) x [bx0, bx1)``."""
        k, blocks, nbx = self.k, self.blocks, self.bx_count
        by, bx = np.mgrid[by0:by1, bx0:bx1]
        block = (by * nbx + bx).reshape(-1)
        for p in range(self.parts_max):
            self.centroid_x[p * blocks + block] = np.nan
            self.centroid_y[p * blocks + block] = np.nan
            self.thick[p * blocks + block] = False
        window = self.part[(by0 + 1) * k : (by1 + 1) * k, (bx0 + 1) * k : (bx1 + 1) * k]
        cells = window.reshape(by1 - by0, k, bx1 - bx0, k)
        if k > 1:
            # 2 x 2 squares of one part inside one block (never across a block side).
            a, b = cells[:, :-1, :, :-1], cells[:, 1:, :, :-1]
            c, d = cells[:, :-1, :, 1:], cells[:, 1:, :, 1:]
            square = (a > 0) & (a == b) & (a == c) & (a == d)
            sby, sy, sbx, sx = np.nonzero(square)
            part = a[sby, sy, sbx, sx].astype(np.int64)
            self.thick[(part - 1) * blocks + (by0 + sby) * nbx + bx0 + sbx] = True
        full = (cells == 1).all(axis=(1, 3)).reshape(-1)
        self.centroid_x[block[full]] = bx.reshape(-1)[full] * k + (k - 1) / 2
        self.centroid_y[block[full]] = by.reshape(-1)[full] * k + (k - 1) / 2
        pick = np.flatnonzero(~full & (cells > 0).any(axis=(1, 3)).reshape(-1))
        if pick.size == 0:
            return
        pby, pbx = np.divmod(pick, bx1 - bx0)
        part = cells[pby, :, pbx, :].reshape(pick.size, k * k).astype(np.int64)
        oy, ox = np.divmod(np.arange(k * k), k)
        iy = (by0 + pby)[:, None] * k + oy[None, :]
        ix = (bx0 + pbx)[:, None] * k + ox[None, :]
        used = part > 0
        nodes = (part - 1) * blocks + block[pick][:, None]
        nodes, ix, iy = nodes[used], ix[used], iy[used]
        uniq, inverse, counts = np.unique(nodes, return_inverse=True, return_counts=True)
        self.centroid_x[uniq] = np.bincount(inverse, weights=ix) / counts
        self.centroid_y[uniq] = np.bincount(inverse, weights=iy) / counts

    def _slots(self, by0: int, by1: int, bx0: int, bx1: int) -> None:
        """Rewrite the out-edges of every node of blocks ``[by0, by1) x [bx0, bx1)``."""
        k, blocks, nbx = self.k, self.blocks, self.bx_count
        nby_r, nbx_r = by1 - by0, bx1 - bx0
        by, bx = np.mgrid[by0:by1, bx0:bx1]
        block = by * nbx + bx
        for p in range(self.parts_max):
            self.target[p * blocks + block.reshape(-1)] = _NO_EDGE
        part = self.part
        r_lo, r_hi = (by0 + 1) * k, (by1 + 1) * k
        c_lo, c_hi = (bx0 + 1) * k, (bx1 + 1) * k

        def column(col: int) -> npt.NDArray[np.int16]:  # (nby_r, k, nbx_r)
            cut = part[r_lo:r_hi, c_lo + col : c_hi + col : k]
            return cut.reshape(nby_r, k, nbx_r)

        def row(r: int) -> npt.NDArray[np.int16]:  # (nby_r, k, nbx_r)
            cut = part[r_lo + r : r_hi + r : k, c_lo:c_hi]
            return cut.reshape(nby_r, nbx_r, k).transpose(0, 2, 1)

        def cell(r: int, c: int) -> npt.NDArray[np.int16]:  # (nby_r, nbx_r)
            return part[r_lo + r : r_hi + r : k, c_lo + c : c_hi + c : k]

        sides = (
            (0, column(k - 1), column(k), 0, 1),  # east
            (1, column(0), column(-1), 0, -1),  # west
            (2, row(k - 1), row(k), 1, 0),  # north
            (3, row(0), row(-1), -1, 0),  # south
        )
        for direction, own, other, dby, dbx in sides:
            keep = _first_pairs(own, other)
            iby, _, ibx = np.nonzero(keep)
            self._write(direction, own[keep], block[iby, ibx],
                        other[keep], block[iby, ibx] + dby * nbx + dbx)  # fmt: skip
        corners = (  # own corner cell, the diagonal one, the two beside both
            (4, (k - 1, k - 1), (k, k), (k - 1, k), (k, k - 1), 1, 1),  # north-east
            (5, (0, 0), (-1, -1), (0, -1), (-1, 0), -1, -1),  # south-west
            (6, (k - 1, 0), (k, -1), (k - 1, -1), (k, 0), 1, -1),  # north-west
            (7, (0, k - 1), (-1, k), (0, k), (-1, k - 1), -1, 1),  # south-east
        )
        for direction, a, b, c, d, dby, dbx in corners:
            own, other = cell(*a), cell(*b)
            keep = (own > 0) & (other > 0) & (cell(*c) > 0) & (cell(*d) > 0)
            self._write(direction, own[keep], block[keep],
                        other[keep], block[keep] + dby * nbx + dbx)  # fmt: skip

    def _write(
        self,
        direction: int,
        own_part: npt.NDArray[np.int16],
        own_block: npt.NDArray[np.int64],
        other_part: npt.NDArray[np.int16],
        other_block: npt.NDArray[np.int64],
    ) -> None:
        src = (own_part.astype(np.int64) - 1) * self.blocks + own_block
        dst = (other_part.astype(np.int64) - 1) * self.blocks + other_block
        slot = other_part.astype(np.int64) - 1
        self.target[src, direction, slot] = dst
        dx = self.centroid_x[src] - self.centroid_x[dst]
        dy = self.centroid_y[src] - self.centroid_y[dst]
        # Diagonal edges cross a passable 2 x 2 corner; side edges move diagonally only if
        # both parts can (see ``thick``).
        diagonal = direction >= 4 or (self.thick[src] & self.thick[dst])
        weight = self.resolution_m * fine_metric(dx, dy, diagonal)
        # A zero weight would read as "no edge" in scipy's sparse graphs.
        self.weight[src, direction, slot] = np.maximum(weight, 1e-9 * self.resolution_m)

    def _compress(self) -> csr_array:
        n = self.nodes
        flat = self.target.reshape(n, -1)
        present = flat >= 0
        indptr = np.zeros(n + 1, dtype=np.int32)
        np.cumsum(present.sum(axis=1), out=indptr[1:])
        indices = flat[present]
        data = self.weight.reshape(n, -1)[present]
        return csr_array((data, indices, indptr), shape=(n, n))


def fine_metric(
    dx: npt.NDArray[np.floating[Any]] | npt.NDArray[np.integer[Any]],
    dy: npt.NDArray[np.floating[Any]] | npt.NDArray[np.integer[Any]],
    diagonal: npt.NDArray[np.bool_] | bool,
) -> npt.NDArray[np.float64]:
    """Length in cells of an offset on the fine grid: octile where diagonal moves are
    possible, Manhattan where they are not (a part without a passable 2 x 2 square)."""
    ax, ay = np.abs(dx), np.abs(dy)
    octile = np.maximum(ax, ay) + (np.sqrt(2.0) - 1.0) * np.minimum(ax, ay)
    result: npt.NDArray[np.float64] = np.where(diagonal, octile, ax + ay)
    return result


def _first_pairs(a: npt.NDArray[np.int16], b: npt.NDArray[np.int16]) -> npt.NDArray[np.bool_]:
    """Along axis 1, where ``(a, b)`` are both parts (> 0) and the pair is new in its group.

    Axis 1 runs along a shared block side; each pair of touching parts is kept once.
    """
    valid = (a > 0) & (b > 0)
    code = a.astype(np.int32) * 4096 + b
    keep = valid.copy()
    for j in range(1, a.shape[1]):
        for i in range(j):
            keep[:, j] &= ~(valid[:, i] & (code[:, i] == code[:, j]))
    return keep
