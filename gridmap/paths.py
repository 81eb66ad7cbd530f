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
    along = _cells_along(pts, geometry)
    if along is None:
        return True
    first, rest = along
    res = geometry.resolution_m
    reach = math.floor(radius_m / res)
    # Only the cells within reach of the polyline are read: test those, not the whole grid.
    x0, y0 = (int(v) for v in np.maximum(np.minimum(first.min(0), rest.min(0)) - reach, 0))
    top = np.maximum(first.max(0), rest.max(0)) + reach + 1
    x1, y1 = (int(v) for v in np.minimum(top, (geometry.width, geometry.height)))
    occupied = np.asarray(window(slice(y0, y1), slice(x0, x1))) == OCCUPIED
    if occupied.shape != (y1 - y0, x1 - x0):
        raise PlanningError(
            f"the window for rows {y0}:{y1}, columns {x0}:{x1} has shape {occupied.shape}"
        )
    if bool(occupied[first[:, 1] - y0, first[:, 0] - x0].any()):
        return True
    # The disc of cell offsets (dx, dy) within the radius is, row by row, a run of dx: the
    # occupied cells of each run are a difference of the row's prefix sums; every path cell
    # and every row of its disc at once.
    before = np.zeros((occupied.shape[0], occupied.shape[1] + 1), dtype=np.int32)
    np.cumsum(occupied, axis=1, dtype=np.int32, out=before[:, 1:])
    dys, halves = _disc_rows(reach, res, radius_m)
    rows = (rest[:, 1:2] - y0) + dys
    cols = rest[:, 0:1] - x0
    lo = np.maximum(cols - halves, 0)
    hi = np.minimum(cols + halves + 1, occupied.shape[1])
    on = (rows >= 0) & (rows < occupied.shape[0])
    rows, lo, hi = rows[on], lo[on], hi[on]
    return bool((before[rows, hi] > before[rows, lo]).any())


@functools.lru_cache(maxsize=32)
def _disc_rows(
    reach: int, res: float, radius_m: float
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """(dy, half) per row of the disc: the offsets (dx, dy), |dx|, |dy| <= reach, whose
    centres are within ``radius_m`` (the planner's rule, in its own float arithmetic) are
    those with |dx| <= half."""
    rows = []
    for dy in range(-reach, reach + 1):
        inside = [dx for dx in range(reach + 1) if (dx * dx + dy * dy) * res**2 <= radius_m**2]
        if inside:
            rows.append((dy, max(inside)))
    table = np.array(rows, dtype=np.int64).reshape(-1, 2)
    table.flags.writeable = False
    return table[:, 0], table[:, 1]


def _cells_along(
    pts: npt.NDArray[np.float64], geometry: GridGeometry
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]] | None:
    """The (ix, iy) cells of the first segment and of the rest of a polyline, sampled at half
    a cell (with repeats); None if either leaves the grid."""
    res = geometry.resolution_m
    lo = np.array([geometry.origin_x_m, geometry.origin_y_m]) - res
    hi = lo + np.array([geometry.width + 2, geometry.height + 2]) * res
    if bool(((pts < lo) | (pts > hi)).any()):
        # A vertex a cell or more off the grid: its own sample is off too (and its segments,
        # which could be of any length, are never sampled).
        return None
    steps = pts[1:] - pts[:-1]
    n = np.maximum(1, np.ceil(np.hypot(steps[:, 0], steps[:, 1]) / (0.5 * res))).astype(np.int64)
    # Sample k of n along a segment is at a + (k / n) (b - a), k = 1..n.
    seg = np.repeat(np.arange(len(steps)), n)
    k = np.arange(1, seg.size + 1) - np.repeat(np.cumsum(n) - n, n)
    t = k.astype(np.float64) / n[seg]
    xy = np.concatenate([pts[:2], pts[:-1][seg] + t[:, None] * steps[seg]])
    ix = np.floor((xy[:, 0] - geometry.origin_x_m) / res).astype(np.int64)
    iy = np.floor((xy[:, 1] - geometry.origin_y_m) / res).astype(np.int64)
    if bool(((ix < 0) | (ix >= geometry.width) | (iy < 0) | (iy >= geometry.height)).any()):
        return None
    cells = np.stack([ix, iy], axis=1)
    # Rows: pts[0], pts[1], then the samples of segment 0 (n[0] of them), then the rest.
    first = np.concatenate([cells[:1], cells[2 : 2 + n[0]]])
    rest = np.concatenate([cells[1:2], cells[2 + n[0] :]])
    return first, rest
