"""The inflated traversability grid at the map's resolution, kept up to date from map changes.

A cell is passable when it is known free and its centre is farther than the robot radius
from every occupied centre (the rule of :func:`gridmap.planning.traversable`, which measures
it with a Euclidean distance transform). Here the same set is computed as "free and not in the
occupied cells dilated by the robot's disc", with the disc cut into a few rectangles so that
each dilation is two running maxima (``scipy.ndimage.maximum_filter1d``, linear in the cells
whatever the radius). :class:`Traversability` keeps the grid between map versions and
recomputes only windows around the cells that changed.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from gridmap.errors import PlanningError
from gridmap.replica import changed_flat
from protocol.grid import FREE, OCCUPIED, GridGeometry

__all__ = ["Traversability", "changed_cells", "cover", "disc_rectangles", "inflate"]

#: Side of the square tiles (cells) whose changes mark a window for recomputation.
_TILE_CELLS = 8


@functools.cache
def _disc_rectangles(radius_m: float, resolution_m: float) -> tuple[tuple[int, int], ...]:
    return tuple(disc_rectangles(radius_m, resolution_m))


def disc_rectangles(radius_m: float, resolution_m: float) -> list[tuple[int, int]]:
    """Half-sizes ``(a, b)`` of rectangles ``[-a, a] x [-b, b]`` (rows x columns) whose union
    is the set of cell offsets within ``radius_m`` (centre to centre).

    The distance of an offset is computed as ``scipy.ndimage.distance_transform_edt`` computes
    it (``sqrt((dy * res)**2 + (dx * res)**2)``), so the dilation blocks exactly the cells
    that the distance transform finds within the radius.
    """
    reach = math.floor(radius_m / resolution_m) + 1
    offsets = np.arange(-reach, reach + 1)
    dy, dx = np.meshgrid(offsets, offsets, indexing="ij")
    inside = np.sqrt((dy * resolution_m) ** 2 + (dx * resolution_m) ** 2) <= radius_m
    half_width: dict[int, int] = {}
    for row in range(inside.shape[0]):
        cols = np.flatnonzero(inside[row])
        if cols.size:
            half_width[abs(int(offsets[row]))] = int(offsets[cols[-1]])
    rectangles: list[tuple[int, int]] = []
    for width in sorted(set(half_width.values()), reverse=True):
        rows = max(a for a, b in half_width.items() if b >= width)
        rectangles.append((rows, width))
    return rectangles


def inflate(
    cells: npt.NDArray[np.int8], resolution_m: float, radius_m: float
) -> npt.NDArray[np.bool_]:
    """Known-free cells farther than ``radius_m`` from every occupied cell (centre to centre).

    Equal to :func:`gridmap.planning.traversable` on the same cells, cell for cell.
    """
    free: npt.NDArray[np.bool_] = np.equal(cells, FREE)
    occupied = np.equal(cells, OCCUPIED)
    if not occupied.any():
        return free
    source = occupied.view(np.uint8)
    blocked = np.zeros(cells.shape, dtype=np.uint8)
    for rows, cols in _disc_rectangles(radius_m, resolution_m):  # the same few each call
        spread = ndimage.maximum_filter1d(source, 2 * cols + 1, axis=1, mode="constant")
        if rows:
            spread = ndimage.maximum_filter1d(spread, 2 * rows + 1, axis=0, mode="constant")
        blocked |= spread
    result: npt.NDArray[np.bool_] = free & (blocked == 0)
    return result


class Traversability:
    """The passable cells of a changing map, recomputed around changes only.

    Call :meth:`update` with each new version of the map; it compares it with the last one,
    recomputes the windows around changed cells and returns them.
    """

    def __init__(self, geometry: GridGeometry, radius_m: float) -> None:
        """Start from an all-unknown map (nothing passable).

        Raises:
            PlanningError: the radius is negative or not finite.
        """
        if not (math.isfinite(radius_m) and radius_m >= 0):
            raise PlanningError(f"radius_m must be a finite number >= 0, got {radius_m}")
        self.geometry = geometry
        self.radius_m = float(radius_m)
        shape = (geometry.height, geometry.width)
        self._cells = np.full(shape, -1, dtype=np.int8)
        self._passable = np.zeros(shape, dtype=bool)
        #: Cells a change reaches: the disc, plus one for the frontier and block neighbours.
        self.margin_cells = math.floor(radius_m / geometry.resolution_m) + 2

    @property
    def passable(self) -> npt.NDArray[np.bool_]:
        """A read-only view of the passable cells, ``[iy, ix]``."""
        view = self._passable.view()
        view.flags.writeable = False
        return view

    @property
    def cells(self) -> npt.NDArray[np.int8]:
        """A read-only view of the map version last passed to :meth:`update`."""
        view = self._cells.view()
        view.flags.writeable = False
        return view

    def update(self, cells: npt.NDArray[np.int8]) -> list[tuple[slice, slice]]:
        """Bring the grid to ``cells``; return the windows ``(rows, cols)`` recomputed.

        Every cell whose passability changed lies in a returned window.

        Raises:
            PlanningError: the cells do not match the geometry.
        """
        cells = np.asarray(cells)
        if cells.shape != self._cells.shape:
            raise PlanningError(f"cells shape {cells.shape} does not match {self._cells.shape}")
        windows = self._windows(*changed_cells(cells, self._cells))
        res, m = self.geometry.resolution_m, self.margin_cells
        height, width = cells.shape
        for rows, cols in windows:
            # Recompute from the window grown by the margin, keep the inner part.
            r0, r1 = max(rows.start - m, 0), min(rows.stop + m, height)
            c0, c1 = max(cols.start - m, 0), min(cols.stop + m, width)
            fresh = inflate(cells[r0:r1, c0:c1], res, self.radius_m)
            self._passable[rows, cols] = fresh[
                rows.start - r0 : rows.stop - r0, cols.start - c0 : cols.stop - c0
            ]
        for rows, cols in windows:  # every changed cell lies in a window
            self._cells[rows, cols] = cells[rows, cols]
        return windows

    def _windows(
        self, iy: npt.NDArray[np.int64], ix: npt.NDArray[np.int64]
    ) -> list[tuple[slice, slice]]:
        """Rectangles of tiles covering the changed cells ``(iy, ix)`` grown by the margin
        (see cover)."""
        if iy.size == 0:
            return []
        t = _TILE_CELLS
        height, width = self._cells.shape
        rows, cols = -(-height // t), -(-width // t)
        tiles = np.zeros((rows, cols), dtype=bool)
        tiles[iy // t, ix // t] = True
        grow = -(-self.margin_cells // t)
        square = np.ones((3, 3), dtype=bool)
        if grow:
            tiles = ndimage.binary_dilation(tiles, structure=square, iterations=grow)
        return [
            (slice(r0 * t, min(r1 * t, height)), slice(c0 * t, min(c1 * t, width)))
            for r0, r1, c0, c1 in cover(np.asarray(tiles, dtype=bool))
        ]


def changed_cells(
    new: npt.NDArray[np.int8], old: npt.NDArray[np.int8]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Rows and columns of the cells where two int8 grids of one shape differ (compared a
    word at a time: :func:`gridmap.replica.changed_flat`)."""
    flat = changed_flat(new.reshape(-1), old.reshape(-1)).astype(np.int64)
    width = new.shape[1]
    return flat // width, flat % width


def cover(mask: npt.NDArray[np.bool_], *, fill: float = 0.5) -> list[tuple[int, int, int, int]]:
    """Rectangles ``(r0, r1, c0, c1)`` covering every True cell of ``mask``, each at least
    ``fill`` full or one cell thin: bounding boxes of the 8-connected groups, halved along
    their longer side while they are emptier than that (an L of changes is two windows, not
    its whole bounding box)."""
    labels, _ = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    pending = [
        (box[0].start, box[0].stop, box[1].start, box[1].stop)
        for box in ndimage.find_objects(labels)
        if box is not None
    ]
    result: list[tuple[int, int, int, int]] = []
    while pending:
        r0, r1, c0, c1 = pending.pop()
        part = mask[r0:r1, c0:c1]
        rows, cols = np.flatnonzero(part.any(axis=1)), np.flatnonzero(part.any(axis=0))
        if rows.size == 0:
            continue
        r0, r1, c0, c1 = r0 + rows[0], r0 + rows[-1] + 1, c0 + cols[0], c0 + cols[-1] + 1
        part = mask[r0:r1, c0:c1]
        if part.mean() >= fill or min(r1 - r0, c1 - c0) <= 1:
            result.append((int(r0), int(r1), int(c0), int(c1)))
        elif r1 - r0 >= c1 - c0:
            middle = (r0 + r1) // 2
            pending += [(r0, middle, c0, c1), (middle, r1, c0, c1)]
        else:
            middle = (c0 + c1) // 2
            pending += [(r0, r1, c0, middle), (r0, r1, middle, c1)]
    return sorted(result)
