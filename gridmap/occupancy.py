"""A trinary occupancy grid with its geometry, and reachability on it."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from gridmap.errors import MapError
from protocol.grid import CELL_VALUES, FREE, OCCUPIED, UNKNOWN, GridGeometry

__all__ = ["OccupancyMap", "reachable_free"]


@dataclass(frozen=True, slots=True, kw_only=True)
class OccupancyMap:
    """A trinary occupancy grid: ``cells[iy, ix]`` in {-1, 0, 100}, row 0 at the origin.

    The array is copied and made read-only on construction.
    """

    geometry: GridGeometry
    cells: npt.NDArray[np.int8]

    def __post_init__(self) -> None:
        cells = self.cells
        if not isinstance(cells, np.ndarray):
            raise MapError(f"cells must be a numpy array, got {type(cells).__name__}")
        if cells.dtype != np.int8:
            raise MapError(f"cells must have dtype int8, got {cells.dtype}; use astype(np.int8)")
        expected = (self.geometry.height, self.geometry.width)
        if cells.shape != expected:
            raise MapError(
                f"cells shape {cells.shape} does not match geometry (height, width) {expected}"
            )
        _check_cell_values(cells)
        frozen = np.array(cells, dtype=np.int8, copy=True)
        frozen.flags.writeable = False
        object.__setattr__(self, "cells", frozen)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, OccupancyMap):
            return NotImplemented
        return self.geometry == other.geometry and np.array_equal(self.cells, other.cells)

    def __hash__(self) -> int:
        return hash((self.geometry, self.cells.tobytes()))

    def value_at(self, x_m: float, y_m: float) -> int:
        """The cell value at a point of the map frame; UNKNOWN off the grid."""
        ix, iy = self.geometry.world_to_cell(x_m, y_m)
        if not self.geometry.contains(ix, iy):
            return UNKNOWN
        return int(self.cells[iy, ix])

    def is_free(self, x_m: float, y_m: float) -> bool:
        """Whether the point lies on a FREE cell (False off the grid or for non-finite input)."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return False
        return self.value_at(x_m, y_m) == FREE

    @property
    def free_count(self) -> int:
        """Number of FREE cells."""
        return int(np.count_nonzero(self.cells == FREE))


#: Cells checked at once by :func:`_check_cell_values`: its boolean temporaries stay this
#: small (a few MB) instead of growing with the map (four full-grid masks before).
_CHECK_CELLS = 1 << 20


def _check_cell_values(cells: npt.NDArray[np.int8]) -> None:
    """Raise MapError naming the first cell (row-major) whose value is not trinary."""
    rows = max(1, _CHECK_CELLS // max(1, cells.shape[1]))
    for r0 in range(0, cells.shape[0], rows):
        block = cells[r0 : r0 + rows]
        # Three comparisons: 12x faster than np.isin on a 16M-cell map (8 ms vs 92 ms).
        bad = block == FREE
        bad |= block == UNKNOWN
        bad |= block == OCCUPIED
        np.logical_not(bad, out=bad)
        if bad.any():
            iy, ix = (int(v) for v in np.argwhere(bad)[0])
            raise MapError(
                f"cell (ix={ix}, iy={r0 + iy}) has value {int(block[iy, ix])}; "
                f"allowed values are {CELL_VALUES} (unknown, free, occupied)"
            )


def reachable_free(
    occupancy: OccupancyMap, start_cells: Iterable[tuple[int, int]]
) -> npt.NDArray[np.bool_]:
    """FREE cells 8-connected (through FREE cells) to any start cell ``(ix, iy)``.

    Raises:
        MapError: a start cell is off the grid or not FREE.
    """
    free = occupancy.cells == FREE
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    keep: list[int] = []
    for ix, iy in start_cells:
        if not occupancy.geometry.contains(ix, iy):
            raise MapError(f"start cell ({ix}, {iy}) is off the grid")
        if not free[iy, ix]:
            raise MapError(
                f"start cell ({ix}, {iy}) is not free (value {int(occupancy.cells[iy, ix])}); "
                "start robots on free floor"
            )
        keep.append(int(labels[iy, ix]))
    return np.isin(labels, np.array(keep, dtype=labels.dtype))
