"""Goal utility V(j) of Dewan et al. 2013 §III-C ("visibility gain"), per sensor.

A floor goal is worth the unknown floor a UGV's laser would cross from it; a MAV goal the
cells still to map under its depth footprint.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from protocol.grid import OCCUPIED, UNKNOWN, GridGeometry

__all__ = ["UTILITY_STEP_M", "floor_utility", "footprint_utility"]

#: Distance between the samples of a utility ray.
UTILITY_STEP_M = 0.1
#: Goals cast at once: the samples of a batch are a few arrays of goals x rays x steps
#: (32 x 80 a goal at 8 m), ~90 MB for 700 goals at once, ~16 MB for 128.
_BATCH_GOALS = 128


def floor_utility(
    floor: npt.NDArray[np.int8],
    geometry: GridGeometry,
    cells: Sequence[tuple[int, int]],
    *,
    range_m: float,
    rays: int,
) -> npt.NDArray[np.float64]:
    """Unknown floor cells a laser at each cell would cross: rays to ``range_m`` that stop at
    the first cell known occupied (unknown cells are crossed: the laser finds out)."""
    grid = np.asarray(floor)
    if not cells:
        return np.zeros(0)
    res = geometry.resolution_m
    # Samples every UTILITY_STEP_M (or every cell on coarser maps): V only ranks goals, and
    # at 0.03 m a sample per cell made the ray cast most of a building-scale iteration.
    stride = max(1.0, UTILITY_STEP_M / res)
    steps = max(1, int(range_m / (res * stride)))
    angles = np.linspace(0.0, 2 * math.pi, rays, endpoint=False)
    t = np.arange(1, steps + 1, dtype=np.float64) * stride
    # Each sample stands for the area its ray sweeps there (ray spacing grows with range),
    # in cells: arc (2 pi t / rays) times the step (stride).
    weight = (2 * math.pi * t / rays * stride)[None, None, :]
    return np.concatenate(
        [
            _unknown_crossed(
                grid, geometry, cells[i : i + _BATCH_GOALS], angles=angles, t=t, weight=weight
            )
            for i in range(0, len(cells), _BATCH_GOALS)
        ]
    )


def _unknown_crossed(
    grid: npt.NDArray[np.int8],
    geometry: GridGeometry,
    cells: Sequence[tuple[int, int]],
    *,
    angles: npt.NDArray[np.float64],
    t: npt.NDArray[np.float64],
    weight: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """:func:`floor_utility` of a batch of goals."""
    origin = np.array(cells, dtype=np.float64) + 0.5  # (G, 2) in cells
    px = origin[:, 0, None, None] + np.cos(angles)[None, :, None] * t[None, None, :]
    py = origin[:, 1, None, None] + np.sin(angles)[None, :, None] * t[None, None, :]
    ix = np.floor(px).astype(np.int64)
    iy = np.floor(py).astype(np.int64)
    inside = (ix >= 0) & (ix < geometry.width) & (iy >= 0) & (iy < geometry.height)
    values = np.full(ix.shape, OCCUPIED, dtype=np.int8)
    values[inside] = grid[iy[inside], ix[inside]]
    stopped = np.cumsum(values == OCCUPIED, axis=2) > 0
    seen_unknown = (values == UNKNOWN) & ~stopped
    return np.asarray((seen_unknown * weight).sum(axis=(1, 2)), dtype=np.float64)


def footprint_utility(
    todo: npt.NDArray[np.bool_], cells: Sequence[tuple[int, int]], radius_cells: int
) -> npt.NDArray[np.float64]:
    """Cells still to map (``todo``) within a square of ``radius_cells`` around each cell.

    Counted in each cell's square alone: a summed-area table of the whole grid cost four
    int64 grids (128 MB at 4 M cells, the coordinator's peak) and a pass over every cell for
    a few squares.
    """
    todo = np.asarray(todo, dtype=bool)
    out = np.empty(len(cells))
    h, w = todo.shape
    for i, (cx, cy) in enumerate(cells):
        x0, x1 = max(0, cx - radius_cells), min(w, cx + radius_cells + 1)
        y0, y1 = max(0, cy - radius_cells), min(h, cy + radius_cells + 1)
        out[i] = np.count_nonzero(todo[y0:y1, x0:x1])
    return out
