"""Paths between planner and vehicle: cell paths as polylines, and whether a map blocks one.

The coordinator plans every robot's path on the fused map (the distance field it already
computed for costs) and sends it with the assignment as a polyline; the agent drives it
unless its own map says the path is blocked (issue 9). :func:`cell_path_polyline` turns a
planner's fine-cell path into the few vertices that describe it exactly (interior cells of a
straight run are dropped, so the polyline passes through the same cell centres), and
:func:`path_blocked` is the agent's check.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from gridmap.errors import PlanningError
from protocol.grid import OCCUPIED, GridGeometry

__all__ = ["Window", "cell_path_polyline", "path_blocked", "path_blocked_in"]

#: ``window(rows, cols)``: a map's cells ``[rows, cols]`` (see :func:`path_blocked_in`).
Window = Callable[[slice, slice], npt.NDArray[np.int8]]


def cell_path_polyline(
    cells: Sequence[tuple[int, int]], geometry: GridGeometry
) -> npt.NDArray[np.float32]:
    """The (n, 2) float32 world polyline through the centres of ``cells``, vertices only.

    A vertex is kept where the step between consecutive cells changes; the first and last
    cells are always kept. Consecutive repeats of a cell are dropped.

    Raises:
        PlanningError: two consecutive cells are not 8-neighbours.
    """
    if not cells:
        return np.zeros((0, 2), dtype=np.float32)
    arr = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    keep_distinct = np.ones(len(arr), dtype=bool)
    keep_distinct[1:] = np.any(arr[1:] != arr[:-1], axis=1)
    arr = arr[keep_distinct]
    steps = np.diff(arr, axis=0)
    if steps.size and int(np.abs(steps).max()) > 1:
        raise PlanningError("a cell path must move between 8-neighbouring cells")
    keep = np.ones(len(arr), dtype=bool)
    if len(arr) > 2:
        # Cell i (interior) is a vertex when the step into it differs from the step out.
        keep[1:-1] = np.any(steps[1:] != steps[:-1], axis=1)
    vertices = arr[keep]
    res = geometry.resolution_m
    xy = np.empty((len(vertices), 2), dtype=np.float64)
    xy[:, 0] = geometry.origin_x_m + (vertices[:, 0] + 0.5) * res
    xy[:, 1] = geometry.origin_y_m + (vertices[:, 1] + 0.5) * res
    return xy.astype(np.float32)


def path_blocked(
    cells: npt.NDArray[np.int8],
    geometry: GridGeometry,
    path_xy: npt.NDArray[np.floating] | Sequence[tuple[float, float]],
    radius_m: float,
) -> bool:
    """Whether ``cells`` forbids driving the polyline ``path_xy`` with a robot of ``radius_m``.

    The first point is where the robot stands and the second where the planned path starts
    (the planner's start cell, the nearest cell clear of obstacles): the first segment must
    only not cross an occupied cell, since a robot may stand closer than its radius to a
    wall. From the second point on, every cell the polyline passes (sampled at half a cell)
    must have no occupied cell centre within ``radius_m`` of its centre — the planner's own
    rule (:func:`gridmap.planning.traversable`), restricted to occupied cells: an unknown cell
    on the path is not a block (the planner saw it free on a map that knew more). A polyline
    leaving the grid is blocked.

    Raises:
        PlanningError: cells do not match the geometry, the radius is negative or NaN, or
            the polyline is not (n, 2) with finite coordinates.
    """
    grid = np.asarray(cells)
    if grid.shape != (geometry.height, geometry.width):
        raise PlanningError(
            f"cells shape {grid.shape} does not match geometry {(geometry.height, geometry.width)}"
        )
    return path_blocked_in(lambda rows, cols: grid[rows, cols], geometry, path_xy, radius_m)


def path_blocked_in(
    window: Window,
    geometry: GridGeometry,
    path_xy: npt.NDArray[np.floating] | Sequence[tuple[float, float]],
    radius_m: float,
) -> bool:
    """:func:`path_blocked` on a map read only where the check needs it.

    ``window(rows, cols)`` gives the map's cells ``[rows, cols]`` (two slices within the
    grid): the map is read once, on the polyline's bounding box grown by the radius, so an
    owner whose map is a join of grids joins only that box, not the whole grid.

    Raises:
        PlanningError: as :func:`path_blocked` (but the map's shape is not checked).
    """
    if not (math.isfinite(radius_m) and radius_m >= 0):
        raise PlanningError(f"radius_m must be a finite number >= 0, got {radius_m}")
    pts = np.asarray(path_xy, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or not bool(np.isfinite(pts).all()):
        raise PlanningError("path_xy must be an (n, 2) array of finite coordinates")
    if len(pts) < 2:
        return False
    first = _cells_along(pts[:2], geometry)
    rest = _cells_along(pts[1:], geometry)
    if first is None or rest is None:
        return True
    res = geometry.resolution_m
    reach = math.floor(radius_m / res)
    # Only the cells within reach of the polyline are read: test those, not the whole grid.
    along = np.concatenate([first, rest])
    x0, y0 = (int(v) for v in np.maximum(along.min(axis=0) - reach, 0))
    x1, y1 = (
        int(v) for v in np.minimum(along.max(axis=0) + reach + 1, (geometry.width, geometry.height))
    )
    occupied = np.asarray(window(slice(y0, y1), slice(x0, x1))) == OCCUPIED
    if occupied.shape != (y1 - y0, x1 - x0):
        raise PlanningError(
            f"the window for rows {y0}:{y1}, columns {x0}:{x1} has shape {occupied.shape}"
        )
    if bool(occupied[first[:, 1] - y0, first[:, 0] - x0].any()):
        return True
    # The disc of cell offsets (dx, dy) within the radius is, row by row, a run of dx:
    # count the occupied cells of each run from the row's prefix sums, all cells at once.
    before = np.zeros((occupied.shape[0], occupied.shape[1] + 1), dtype=np.int32)
    np.cumsum(occupied, axis=1, dtype=np.int32, out=before[:, 1:])
    ix = rest[:, 0] - x0
    iy = rest[:, 1] - y0
    for dy, half in _disc_rows(reach, res, radius_m):
        row = iy + dy
        on = (row >= 0) & (row < occupied.shape[0])
        lo = np.maximum(ix[on] - half, 0)
        hi = np.minimum(ix[on] + half + 1, occupied.shape[1])
        counts = before[row[on], hi] - before[row[on], lo]
        if bool((counts > 0).any()):
            return True
    return False


@functools.lru_cache(maxsize=32)
def _disc_rows(reach: int, res: float, radius_m: float) -> tuple[tuple[int, int], ...]:
    """(dy, half): the offsets (dx, dy), |dx|, |dy| <= reach, whose centres are within
    ``radius_m`` (the planner's rule, in its own float arithmetic) are |dx| <= half."""
    rows = []
    for dy in range(-reach, reach + 1):
        inside = [dx for dx in range(reach + 1) if (dx * dx + dy * dy) * res**2 <= radius_m**2]
        if inside:
            rows.append((dy, max(inside)))
    return tuple(rows)


def _cells_along(
    pts: npt.NDArray[np.float64], geometry: GridGeometry
) -> npt.NDArray[np.int64] | None:
    """The distinct cells a polyline passes, sampled at half a cell; None if it leaves the grid."""
    res = geometry.resolution_m
    samples = [pts[:1]]
    for a, b in itertools.pairwise(pts):
        length = float(np.hypot(*(b - a)))
        n = max(1, math.ceil(length / (0.5 * res)))
        t = np.arange(1, n + 1, dtype=np.float64)[:, None] / n
        samples.append(a + t * (b - a))
    xy = np.concatenate(samples)
    ix = np.floor((xy[:, 0] - geometry.origin_x_m) / res).astype(np.int64)
    iy = np.floor((xy[:, 1] - geometry.origin_y_m) / res).astype(np.int64)
    if bool(((ix < 0) | (ix >= geometry.width) | (iy < 0) | (iy >= geometry.height)).any()):
        return None
    # Distinct (ix, iy) in their lexicographic order, as one sorted key per cell.
    key = np.unique(ix * geometry.height + iy)
    found: npt.NDArray[np.int64] = np.stack([key // geometry.height, key % geometry.height], axis=1)
    return found
