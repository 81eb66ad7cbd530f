"""The fine-cell side of the coarse planning graph (:mod:`gridmap.coarse`).

Pure array functions: the block size for a wanted cell size, the fine grid's metric, the
4-connected parts of each block, and the places where parts of neighbouring blocks touch
(across a shared side, or at a shared corner whose 2 x 2 fine cells are all passable).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from gridmap.errors import PlanningError

__all__ = [
    "Crossing",
    "Rect",
    "block_cells_for",
    "crossings",
    "dirty_rects",
    "fine_metric",
    "label_parts",
]

Rect = tuple[int, int, int, int]  # block rows [by0, by1) x block columns [bx0, bx1)

#: Parts that touch across one block side or corner: the own block's part and the other
#: block's part, the own block's row and column (offsets in the window), the step
#: ``(dby, dbx)`` to the other block, and whether the step is a diagonal move.
Crossing = tuple[
    npt.NDArray[np.int16],
    npt.NDArray[np.int16],
    npt.NDArray[np.intp],
    npt.NDArray[np.intp],
    tuple[int, int],
    bool,
]


def block_cells_for(cell_m: float, resolution_m: float) -> int:
    """Fine cells per block side for a wanted block size: the most cells that fit in
    ``cell_m``, at least 1.

    Raises:
        PlanningError: the size is not a finite number > 0.
    """
    if not (math.isfinite(cell_m) and cell_m > 0):
        raise PlanningError(f"planning_cell_m must be a finite number > 0, got {cell_m}")
    return max(1, math.floor(cell_m / resolution_m + 1e-9))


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


def label_parts(fine: npt.NDArray[np.bool_], k: int) -> npt.NDArray[np.int16]:
    """Part numbers of a block-aligned window: 4-connected pieces of each ``k`` x ``k`` block."""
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


def crossings(part: npt.NDArray[np.int16], k: int, window: Rect) -> list[Crossing]:
    """Every pair of parts of side-by-side or diagonal blocks that touch, for the blocks of
    ``window`` (block rows and columns) of ``part`` (padded by one block all round).

    Sides first (east, west, north, south; each pair of touching parts once per side), then
    corners (north-east, south-west, north-west, south-east).
    """
    by0, by1, bx0, bx1 = window
    nrows, ncols = by1 - by0, bx1 - bx0
    r_lo, r_hi = (by0 + 1) * k, (by1 + 1) * k
    c_lo, c_hi = (bx0 + 1) * k, (bx1 + 1) * k

    def column(col: int) -> npt.NDArray[np.int16]:  # (nrows, k, ncols)
        return part[r_lo:r_hi, c_lo + col : c_hi + col : k].reshape(nrows, k, ncols)

    def row(r: int) -> npt.NDArray[np.int16]:  # (nrows, k, ncols)
        cut = part[r_lo + r : r_hi + r : k, c_lo:c_hi]
        return cut.reshape(nrows, ncols, k).transpose(0, 2, 1)

    def cell(r: int, c: int) -> npt.NDArray[np.int16]:  # (nrows, ncols)
        return part[r_lo + r : r_hi + r : k, c_lo + c : c_hi + c : k]

    found: list[Crossing] = []
    sides = (
        (column(k - 1), column(k), 0, 1),  # east
        (column(0), column(-1), 0, -1),  # west
        (row(k - 1), row(k), 1, 0),  # north
        (row(0), row(-1), -1, 0),  # south
    )
    for own, other, dby, dbx in sides:
        keep = _first_pairs(own, other)
        ib, _, jb = np.nonzero(keep)
        found.append((own[keep], other[keep], ib, jb, (dby, dbx), False))
    corners = (  # own corner cell, the diagonal one, the two beside both
        ((k - 1, k - 1), (k, k), (k - 1, k), (k, k - 1), 1, 1),  # north-east
        ((0, 0), (-1, -1), (0, -1), (-1, 0), -1, -1),  # south-west
        ((k - 1, 0), (k, -1), (k - 1, -1), (k, 0), 1, -1),  # north-west
        ((0, k - 1), (-1, k), (0, k), (-1, k - 1), -1, 1),  # south-east
    )
    for a, b, c, d, dby, dbx in corners:
        own, other = cell(*a), cell(*b)
        keep = (own > 0) & (other > 0) & (cell(*c) > 0) & (cell(*d) > 0)
        rows, cols = np.nonzero(keep)
        found.append((own[keep], other[keep], rows, cols, (dby, dbx), True))
    return found


def dirty_rects(mask: npt.NDArray[np.bool_]) -> list[Rect]:
    """Bounding boxes ``(r0, r1, c0, c1)`` of the 8-connected groups of ``mask``."""
    labels, _ = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    return [
        (box[0].start, box[0].stop, box[1].start, box[1].stop)
        for box in ndimage.find_objects(labels)
        if box is not None
    ]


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
