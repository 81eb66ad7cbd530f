"""Shortest paths on occupancy grids: traversability with a robot radius, Dijkstra planner.

Cells are ``(ix, iy)`` tuples; arrays are indexed ``[iy, ix]`` (see ``protocol.grid``). Moves
go to the 8 neighbours; a diagonal move costs ``sqrt(2)`` cells and is allowed only when both
orthogonal cells it passes are passable too, so paths never cut a blocked corner.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from gridmap.errors import PlanningError
from protocol.grid import FREE, OCCUPIED, GridGeometry

__all__ = ["GridPathPlanner", "GridPlanner", "start_cell", "traversable"]

_NO_PREDECESSOR = -9999  # scipy.sparse.csgraph's marker for "no predecessor"


def traversable(
    cells: npt.NDArray[np.int8], geometry: GridGeometry, radius_m: float
) -> npt.NDArray[np.bool_]:
    """Known-free cells whose centre is farther than ``radius_m`` from every occupied centre.

    Unknown cells are not traversable and do not inflate.

    Raises:
        PlanningError: cells do not match the geometry, or the radius is negative or NaN.
    """
    cells = np.asarray(cells)
    expected = (geometry.height, geometry.width)
    if cells.shape != expected:
        raise PlanningError(f"cells shape {cells.shape} does not match geometry {expected}")
    if not (math.isfinite(radius_m) and radius_m >= 0):
        raise PlanningError(f"radius_m must be a finite number >= 0, got {radius_m}")
    free: npt.NDArray[np.bool_] = np.equal(cells, FREE)
    occupied: npt.NDArray[np.bool_] = np.equal(cells, OCCUPIED)
    if not occupied.any():
        return free
    clearance = ndimage.distance_transform_edt(~occupied, sampling=geometry.resolution_m)
    result: npt.NDArray[np.bool_] = free & (clearance > radius_m)
    return result


class GridPlanner:
    """Dijkstra on the 8-connected graph of passable cells, built once per grid.

    Call :meth:`distances_from` for a source, then :meth:`path_to` for goals from it.
    """

    def __init__(self, passable: npt.NDArray[np.bool_], resolution_m: float) -> None:
        """Build the graph.

        Args:
            passable: ``(height, width)`` booleans, True where the robot may stand.
            resolution_m: cell size in metres.

        Raises:
            PlanningError: not a 2-D boolean array, or a bad resolution.
        """
        passable = np.asarray(passable)
        if passable.ndim != 2 or passable.dtype != np.bool_:
            raise PlanningError(
                f"passable must be a 2-D bool array, got {passable.ndim}-D {passable.dtype}"
            )
        if not (math.isfinite(resolution_m) and resolution_m > 0):
            raise PlanningError(f"resolution_m must be a finite number > 0, got {resolution_m}")
        self.passable = passable.copy()
        self.passable.flags.writeable = False
        self.resolution_m = float(resolution_m)
        self.height, self.width = passable.shape
        self._graph = _grid_graph(self.passable, self.resolution_m)
        self._source: tuple[int, int] | None = None
        self._distances: npt.NDArray[np.float64] | None = None
        self._predecessors: npt.NDArray[np.int32] | None = None
        self._nearest: npt.NDArray[np.intp] | None = None

    def distances_from(self, cell: tuple[int, int]) -> npt.NDArray[np.float64]:
        """Shortest path length (m) from ``cell`` to every cell; inf where unreachable.

        Raises:
            PlanningError: the cell is off the grid or not passable.
        """
        ix, iy = self._check_on_grid(cell)
        if not self.passable[iy, ix]:
            raise PlanningError(
                f"start cell {cell} is not passable; snap it with nearest_passable() first"
            )
        distances, predecessors = dijkstra(
            self._graph, directed=True, indices=iy * self.width + ix, return_predecessors=True
        )
        self._source = (ix, iy)
        self._distances = np.asarray(distances, dtype=np.float64).reshape(self.height, self.width)
        self._predecessors = np.asarray(predecessors, dtype=np.int32)
        result: npt.NDArray[np.float64] = self._distances.copy()
        return result

    def path_to(self, goal: tuple[int, int]) -> list[tuple[int, int]] | None:
        """Cells from the last :meth:`distances_from` source to ``goal``, both included.

        Returns:
            The path, or None when the goal is not passable or not reachable.

        Raises:
            PlanningError: no source set yet, or the goal is off the grid.
        """
        if self._source is None or self._predecessors is None or self._distances is None:
            raise PlanningError("call distances_from(start) before path_to(goal)")
        ix, iy = self._check_on_grid(goal)
        if not math.isfinite(self._distances[iy, ix]):
            return None
        source = self._source[1] * self.width + self._source[0]
        node = iy * self.width + ix
        flat = [node]
        while node != source:
            node = int(self._predecessors[node])
            if node == _NO_PREDECESSOR:  # pragma: no cover - finite distance implies a chain
                raise PlanningError(f"broken predecessor chain to {goal}")
            flat.append(node)
        return [(n % self.width, n // self.width) for n in reversed(flat)]

    def path(self, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]] | None:
        """Shortest path of cells from ``start`` to ``goal``, or None if unreachable."""
        self.distances_from(start)
        return self.path_to(goal)

    def nearest_passable(
        self, cell: tuple[int, int], *, max_distance_m: float = math.inf
    ) -> tuple[int, int] | None:
        """The passable cell nearest (Euclidean) to ``cell``, itself if passable.

        Returns:
            The cell, or None if no passable cell lies within ``max_distance_m``.

        Raises:
            PlanningError: the cell is off the grid.
        """
        ix, iy = self._check_on_grid(cell)
        if self.passable[iy, ix]:
            return ix, iy
        if not self.passable.any():
            return None
        if self._nearest is None:
            _, self._nearest = ndimage.distance_transform_edt(~self.passable, return_indices=True)
        near_iy, near_ix = (int(v) for v in self._nearest[:, iy, ix])
        if math.hypot(near_ix - ix, near_iy - iy) * self.resolution_m > max_distance_m:
            return None
        return near_ix, near_iy

    def _check_on_grid(self, cell: tuple[int, int]) -> tuple[int, int]:
        ix, iy = int(cell[0]), int(cell[1])
        if not (0 <= ix < self.width and 0 <= iy < self.height):
            raise PlanningError(f"cell {cell} is off the {self.width} x {self.height} grid")
        return ix, iy


def _grid_graph(passable: npt.NDArray[np.bool_], resolution_m: float) -> csr_array:
    """Symmetric CSR adjacency of the passable cells (8-connected, no corner cutting)."""
    height, width = passable.shape
    index = np.arange(height * width, dtype=np.int64).reshape(height, width)
    diagonal = resolution_m * math.sqrt(2.0)
    sources: list[npt.NDArray[np.int64]] = []
    targets: list[npt.NDArray[np.int64]] = []
    weights: list[npt.NDArray[np.float64]] = []

    def add(
        ok: npt.NDArray[np.bool_], a: npt.NDArray[np.int64], b: npt.NDArray[np.int64], w: float
    ) -> None:
        src, dst = a[ok], b[ok]
        sources.extend((src, dst))
        targets.extend((dst, src))
        weights.extend((np.full(src.size, w), np.full(src.size, w)))

    p = passable
    # East and north neighbours.
    add(p[:, :-1] & p[:, 1:], index[:, :-1], index[:, 1:], resolution_m)
    add(p[:-1, :] & p[1:, :], index[:-1, :], index[1:, :], resolution_m)
    # North-east and north-west diagonals, each needing both orthogonal cells it brushes.
    lower_left, lower_right = p[:-1, :-1], p[:-1, 1:]
    upper_left, upper_right = p[1:, :-1], p[1:, 1:]
    corner = lower_left & lower_right & upper_left & upper_right
    add(corner, index[:-1, :-1], index[1:, 1:], diagonal)
    add(corner, index[:-1, 1:], index[1:, :-1], diagonal)
    n = height * width
    data = np.concatenate(weights) if weights else np.empty(0)
    rows = np.concatenate(sources) if sources else np.empty(0, dtype=np.int64)
    cols = np.concatenate(targets) if targets else np.empty(0, dtype=np.int64)
    return csr_array((data, (rows, cols)), shape=(n, n))


def start_cell(
    planner: GridPlanner, geometry: GridGeometry, x_m: float, y_m: float
) -> tuple[int, int] | None:
    """The passable cell nearest to a point (clamped onto the grid); None if none is."""
    ix, iy = geometry.world_to_cell(x_m, y_m)
    ix = min(max(ix, 0), geometry.width - 1)
    iy = min(max(iy, 0), geometry.height - 1)
    cell: tuple[int, int] | None = planner.nearest_passable((ix, iy))
    return cell


class GridPathPlanner:
    """A vehicle's path planner (``agents.backend.PathPlanner``) on :class:`GridPlanner`."""

    def __init__(self, robot_radius_m: float) -> None:
        self.robot_radius_m = robot_radius_m

    def plan(
        self,
        cells: npt.NDArray[np.int8],
        geometry: GridGeometry,
        start_xy: tuple[float, float],
        goal_xy: tuple[float, float],
    ) -> list[tuple[float, float]] | None:
        """Start point, then the centres of the path's cells up to the goal cell."""
        planner = GridPlanner(
            traversable(cells, geometry, self.robot_radius_m), geometry.resolution_m
        )
        start = start_cell(planner, geometry, *start_xy)
        goal = geometry.world_to_cell(*goal_xy)
        if start is None or not geometry.contains(*goal):
            return None
        planner.distances_from(start)
        cells_path = planner.path_to(goal)
        if cells_path is None:
            return None
        return [start_xy, *(geometry.cell_to_world(ix, iy) for ix, iy in cells_path)]
