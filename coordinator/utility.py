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
    # Each sample stands for the area its ray sweeps there (ray spacing grows with range),
    # in cells: arc (2 pi t / rays) times the step (stride).
    weight = (2 * math.pi * t / rays * stride)[None, None, :]
    return np.asarray((seen_unknown * weight).sum(axis=(1, 2)), dtype=np.float64)


def footprint_utility(
    todo: npt.NDArray[np.bool_], cells: Sequence[tuple[int, int]], radius_cells: int
) -> npt.NDArray[np.float64]:
    """Cells still to map (``todo``) within a square of ``radius_cells`` around each cell."""
    detected = np.asarray(todo).astype(np.int64)
    table = np.zeros((detected.shape[0] + 1, detected.shape[1] + 1), dtype=np.int64)
    table[1:, 1:] = detected.cumsum(0).cumsum(1)
    out = np.empty(len(cells))
    h, w = detected.shape
    for i, (cx, cy) in enumerate(cells):
        x0, x1 = max(0, cx - radius_cells), min(w, cx + radius_cells + 1)
        y0, y1 = max(0, cy - radius_cells), min(h, cy + radius_cells + 1)
        out[i] = table[y1, x1] - table[y0, x1] - table[y1, x0] + table[y0, x0]
    return out
