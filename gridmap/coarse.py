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
(:func:`gridmap.refine.corridor_path` finds it): the graph connects exactly what the fine grid
connects.

Updates are local. Blocks are grouped in chunks of one block row and ``_CHUNK`` blocks;
node ids are grouped by chunk (the first part of each block, then the blocks' further parts)
and each chunk keeps its own slice of the adjacency, so a change rewrites the chunks it
touches and the chunks around them; the CSR matrix that scipy's Dijkstra reads is a
concatenation of the chunks' slices, never a sort of all edges.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.sparse import csr_array

from gridmap.coarse_cells import Rect, crossings, dirty_rects, fine_metric, label_parts
from gridmap.errors import PlanningError

__all__ = ["CoarseGraph"]

Window = tuple[slice, slice]

#: One chunk's adjacency: out-degree per id, then targets and weights in id order.
Chunk = tuple[npt.NDArray[np.int32], npt.NDArray[np.int32], npt.NDArray[np.float64]]

#: Blocks per chunk (along a block row).
_CHUNK = 32
IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
#: Out-degree per id, then the targets and weights of all edges in id order.
Adjacency = tuple[npt.NDArray[np.int32], npt.NDArray[np.int32], FloatArray]


class CoarseGraph:
    """Nodes, centroids and the weighted adjacency (metres) of a changing passable grid.

    Node ids: chunk ``c = by * tiles + bx // _CHUNK`` owns ids
    ``[c * chunk_size, (c + 1) * chunk_size)``; the first ``_CHUNK`` are the first parts of
    its blocks, the rest its blocks' further parts.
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
        self.tiles = -(-self.bx_count // _CHUNK)
        #: Part number of every fine cell, 0 where not passable, on the grid padded by one
        #: block of nothing all round (fine cell (ix, iy) is at [iy + k, ix + k]).
        self.part = np.zeros(((self.by_count + 2) * k, (self.bx_count + 2) * k), dtype=np.int16)
        self.parts_max = 1
        #: Node id of part ``p >= 2`` of each block at ``[block, p - 2]``; -1 for none.
        self.extra_id = np.full((self.blocks, 0), -1, dtype=np.int64)
        #: :meth:`adjacency` of the current graph, None until asked for after a change.
        self._adjacency: Adjacency | None = None
        self._layout(8)

    # -- lookups --------------------------------------------------------------------------

    @property
    def nodes(self) -> int:
        """Size of the node id space (some ids are unused)."""
        return self.by_count * self.tiles * self.chunk_size

    @property
    def cell_m(self) -> float:
        """Side of a block in metres."""
        return self.k * self.resolution_m

    @property
    def graph(self) -> csr_array:
        """The directed (symmetric) adjacency with weights in metres, ``nodes`` x ``nodes``."""
        return self.with_rows([], [])

    def with_rows(
        self, targets: Sequence[IntArray], weights: Sequence[npt.NDArray[np.float64]]
    ) -> csr_array:
        """The adjacency with extra rows (out-edges only) appended, as a square CSR matrix."""
        counts = [c for c, _, _ in self._chunks]
        counts.append(np.array([t.size for t in targets], dtype=np.int32))
        indptr = np.zeros(self.nodes + len(targets) + 1, dtype=np.int32)
        np.cumsum(np.concatenate(counts), out=indptr[1:])
        indices = np.concatenate(
            [i for _, i, _ in self._chunks] + [t.astype(np.int32) for t in targets]
        )
        data = np.concatenate([d for _, _, d in self._chunks] + list(weights))
        size = self.nodes + len(targets)
        return csr_array((data, indices, indptr), shape=(size, size))

    def adjacency(self) -> Adjacency:
        """Out-degree of every id, then the targets and weights of all edges in id order
        (the rows of :attr:`graph`)."""
        if self._adjacency is None:  # kept until the next update changes the graph
            chunks = self._chunks
            self._adjacency = (
                np.concatenate([c for c, _, _ in chunks]),
                np.concatenate([i for _, i, _ in chunks]),
                np.concatenate([d for _, _, d in chunks]),
            )
        return self._adjacency

    def node_of(self, ix: npt.ArrayLike, iy: npt.ArrayLike) -> IntArray:
        """Node of each fine cell ``(ix, iy)``; -1 where the cell is not passable."""
        ix, iy = np.asarray(ix, dtype=np.int64), np.asarray(iy, dtype=np.int64)
        k = self.k
        return self._ids(iy // k, ix // k, self.part[iy + k, ix + k].astype(np.int64))

    def block_of(self, nodes: npt.ArrayLike) -> IntArray:
        """Block id ``by * bx_count + bx`` of each node (-1 for an unused id)."""
        result: IntArray = self.node_block[np.asarray(nodes, dtype=np.int64)]
        return result

    def neighbours(self, node: int) -> IntArray:
        """Nodes joined to ``node`` by an edge."""
        chunk, local = divmod(int(node), self.chunk_size)
        counts, indices, _ = self._chunks[chunk]
        start = int(counts[:local].sum())
        return indices[start : start + int(counts[local])].astype(np.int64)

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
        dirty = np.zeros((self.by_count, self.tiles), dtype=bool)
        for rows, cols in windows:
            by0, by1 = rows.start // k, -(-rows.stop // k)
            bx0, bx1 = cols.start // k, -(-cols.stop // k)
            if by1 <= by0 or bx1 <= bx0:
                continue
            fine = np.zeros(((by1 - by0) * k, (bx1 - bx0) * k), dtype=bool)
            src = passable[by0 * k : by1 * k, bx0 * k : bx1 * k]
            fine[: src.shape[0], : src.shape[1]] = src
            labels = label_parts(fine, k)
            self.part[(by0 + 1) * k : (by1 + 1) * k, (bx0 + 1) * k : (bx1 + 1) * k] = labels
            dirty[by0:by1, bx0 // _CHUNK : -(-bx1 // _CHUNK)] = True
        if not dirty.any():
            return
        self._adjacency = None
        renumbered = dirty_rects(dirty)
        if not all(self._number(rect) for rect in renumbered):
            dirty[:] = True  # the id layout grew: renumber everything
            renumbered = dirty_rects(dirty)
            for rect in renumbered:
                self._number(rect)
        for rect in renumbered:
            self._shapes(rect)
        # Edges into renumbered chunks start up to one block away: one chunk around.
        ring = ndimage.binary_dilation(dirty, structure=np.ones((3, 3), dtype=bool))
        for rect in dirty_rects(ring):
            self._edges(rect)

    def _chunk_rect(self, rect: Rect) -> Rect:
        """Block columns of whole chunks: ``rect`` given in chunk columns."""
        by0, by1, t0, t1 = rect
        return by0, by1, t0 * _CHUNK, min(t1 * _CHUNK, self.bx_count)

    def _layout(self, spare: int) -> None:
        """Allocate the id space with ``spare`` ids per chunk for further parts (all empty)."""
        self.spare = spare
        self.chunk_size = _CHUNK + spare
        n = self.nodes
        self.node_block = np.full(n, -1, dtype=np.int64)
        self.node_part = np.zeros(n, dtype=np.int64)
        self.centroid_x = np.full(n, np.nan)
        self.centroid_y = np.full(n, np.nan)
        #: Whether a node's part holds a passable 2 x 2 square, i.e. allows diagonal moves.
        self.thick = np.zeros(n, dtype=bool)
        self.extra_id[:] = -1
        empty = (np.zeros(self.chunk_size, dtype=np.int32), np.zeros(0, np.int32), np.zeros(0))
        self._chunks: list[Chunk] = [empty] * (self.by_count * self.tiles)
        self._adjacency = None

    def _first_ids(self, by: IntArray, bx: IntArray) -> IntArray:
        chunk = by * self.tiles + bx // _CHUNK
        result: IntArray = chunk * self.chunk_size + bx % _CHUNK
        return result

    def _ids(self, by: IntArray, bx: IntArray, part: IntArray) -> IntArray:
        """Node ids of parts ``part`` of blocks ``(by, bx)``; -1 where ``part`` is 0."""
        result = np.where(part == 1, self._first_ids(by, bx), -1)
        extra = part >= 2
        if extra.any():
            block = by[extra] * self.bx_count + bx[extra]
            result[extra] = self.extra_id[block, part[extra] - 2]
        return result

    def _blocks(self, by0: int, by1: int, bx0: int, bx1: int) -> npt.NDArray[np.int16]:
        """Parts of the blocks ``[by0, by1) x [bx0, bx1)``: ``(rows, k, cols, k)``."""
        k = self.k
        cut = self.part[(by0 + 1) * k : (by1 + 1) * k, (bx0 + 1) * k : (bx1 + 1) * k]
        return cut.reshape(by1 - by0, k, bx1 - bx0, k)

    def _number(self, rect: Rect) -> bool:
        """Give ids to the parts of the chunks ``rect``; False if the layout must grow."""
        by0, by1, bx0, bx1 = self._chunk_rect(rect)
        most = self._blocks(by0, by1, bx0, bx1).max(axis=(1, 3)).astype(np.int64)
        if int(most.max(initial=0)) > self.parts_max:
            self.parts_max = int(most.max())
            grown = np.full((self.blocks, self.parts_max - 1), -1, dtype=np.int64)
            grown[:, : self.extra_id.shape[1]] = self.extra_id
            self.extra_id = grown
        rows, cols = most.shape
        by = np.repeat(np.arange(by0, by1), cols)
        bx = np.tile(np.arange(bx0, bx1), rows)
        extra = np.maximum(most - 1, 0).reshape(-1)
        chunk = by * self.tiles + bx // _CHUNK
        # Blocks come chunk by chunk (row-major inside a chunk row), so ranks are cumsums.
        per_chunk = np.bincount(chunk - chunk.min(), weights=extra).astype(np.int64)
        if int(per_chunk.max(initial=0)) > self.spare:
            self._layout(max(2 * self.spare, int(per_chunk.max())))
            return False
        chunks = np.unique(chunk)
        ids = (chunks[:, None] * self.chunk_size + np.arange(self.chunk_size)[None, :]).reshape(-1)
        self.node_block[ids] = -1
        self.node_part[ids] = 0
        block = by * self.bx_count + bx
        self.extra_id[block] = -1
        first = most.reshape(-1) >= 1
        self.node_block[self._first_ids(by[first], bx[first])] = block[first]
        self.node_part[self._first_ids(by[first], bx[first])] = 1
        if extra.sum() == 0:
            return True
        # Rank of each further part within its chunk (blocks sorted by chunk, then column).
        order = np.lexsort((bx, chunk))
        e, c, b = extra[order], chunk[order], block[order]
        owner = np.repeat(np.arange(e.size), e)
        before = np.cumsum(e) - e
        chunk_start = np.searchsorted(c, c, side="left")
        rank_in_chunk = np.repeat(before - before[chunk_start], e) + (
            np.arange(owner.size) - np.repeat(before, e)
        )
        part_index = np.arange(owner.size) - np.repeat(before, e)
        new = c[owner] * self.chunk_size + _CHUNK + rank_in_chunk
        self.extra_id[b[owner], part_index] = new
        self.node_block[new] = b[owner]
        self.node_part[new] = part_index + 2
        return True

    def _shapes(self, rect: Rect) -> None:
        """Centroids (mean fine ``(ix, iy)``) and thickness of every node of chunks ``rect``."""
        k = self.k
        by0, by1, bx0, bx1 = self._chunk_rect(rect)
        t0, t1 = rect[2], rect[3]
        chunks = (np.arange(by0, by1)[:, None] * self.tiles + np.arange(t0, t1)[None, :]).ravel()
        ids = (chunks[:, None] * self.chunk_size + np.arange(self.chunk_size)[None, :]).ravel()
        self.centroid_x[ids] = np.nan
        self.centroid_y[ids] = np.nan
        self.thick[ids] = False
        cells = self._blocks(by0, by1, bx0, bx1)  # (r, k, c, k)
        r, _, c, _ = cells.shape
        by = np.broadcast_to(np.arange(by0, by1)[:, None], (r, c)).astype(np.int64)
        bx = np.broadcast_to(np.arange(bx0, bx1)[None, :], (r, c)).astype(np.int64)
        full = (cells == 1).all(axis=(1, 3))
        node = self._first_ids(by[full], bx[full])
        self.centroid_x[node] = bx[full] * k + (k - 1) / 2
        self.centroid_y[node] = by[full] * k + (k - 1) / 2
        # 2 x 2 squares of one part inside one block (never across a block side): a full
        # block of k > 1 has one; a partly passable block is looked at square by square.
        self.thick[node] = k > 1
        pr, pc = np.nonzero(~full & (cells > 0).any(axis=(1, 3)))
        if pr.size == 0:
            return
        blocks = cells[pr, :, pc, :]  # (partial blocks, k, k)
        if k > 1:
            a, b = blocks[:, :-1, :-1], blocks[:, 1:, :-1]
            cc, d = blocks[:, :-1, 1:], blocks[:, 1:, 1:]
            square = (a > 0) & (a == b) & (a == cc) & (a == d)
            si, sy, sx = np.nonzero(square)
            part_of = a[si, sy, sx].astype(np.int64)
            self.thick[self._ids(by[pr[si], pc[si]], bx[pr[si], pc[si]], part_of)] = True
        part = blocks.reshape(pr.size, k * k).astype(np.int64)
        oy, ox = np.divmod(np.arange(k * k), k)
        iy = by[pr, pc][:, None] * k + oy[None, :]
        ix = bx[pr, pc][:, None] * k + ox[None, :]
        used = part > 0
        nodes = self._ids(
            np.broadcast_to(by[pr, pc][:, None], part.shape)[used],
            np.broadcast_to(bx[pr, pc][:, None], part.shape)[used],
            part[used],
        )
        uniq, inverse, counts = np.unique(nodes, return_inverse=True, return_counts=True)
        self.centroid_x[uniq] = np.bincount(inverse, weights=ix[used]) / counts
        self.centroid_y[uniq] = np.bincount(inverse, weights=iy[used]) / counts

    def _edges(self, rect: Rect) -> None:
        """Rebuild the adjacency slices of the chunks ``rect``."""
        cs = self.chunk_size
        by0, by1, bx0, bx1 = self._chunk_rect(rect)
        src: list[IntArray] = []
        dst: list[IntArray] = []
        diag: list[npt.NDArray[np.bool_]] = []
        for own, other, rows, cols, step, is_diagonal in crossings(
            self.part, self.k, (by0, by1, bx0, bx1)
        ):
            oby, obx = rows.astype(np.int64) + by0, cols.astype(np.int64) + bx0
            src.append(self._ids(oby, obx, own.astype(np.int64)))
            dst.append(self._ids(oby + step[0], obx + step[1], other.astype(np.int64)))
            diag.append(np.full(oby.size, is_diagonal))
        s, t = np.concatenate(src), np.concatenate(dst)
        # Side edges move diagonally only if both parts can (see ``thick``).
        diagonal = np.concatenate(diag) | (self.thick[s] & self.thick[t])
        dx = self.centroid_x[s] - self.centroid_x[t]
        dy = self.centroid_y[s] - self.centroid_y[t]
        # A zero weight would read as "no edge" in scipy's sparse graphs.
        weight = np.maximum(self.resolution_m * fine_metric(dx, dy, diagonal), 1e-9)
        order = np.argsort(s, kind="stable")
        s, t32, weight = s[order], t[order].astype(np.int32), weight[order]
        chunks = (np.arange(by0, by1)[:, None] * self.tiles
                  + np.arange(rect[2], rect[3])[None, :]).ravel()  # fmt: skip
        lo = np.searchsorted(s, chunks * cs)
        hi = np.searchsorted(s, (chunks + 1) * cs)
        for chunk, a_, b_ in zip(chunks.tolist(), lo.tolist(), hi.tolist(), strict=True):
            counts = np.bincount(s[a_:b_] - chunk * cs, minlength=cs).astype(np.int32)
            self._chunks[chunk] = (counts, t32[a_:b_], weight[a_:b_])
