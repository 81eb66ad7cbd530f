"""The coarse planner: costs on the block graph, paths checked on the fine grid.

:class:`CoarsePlanner` keeps, for one map geometry and robot radius, the inflated fine grid
(:class:`~gridmap.traversability.Traversability`) and the block graph
(:class:`~gridmap.coarse.CoarseGraph`) and brings both up to date from each new map version,
recomputing only around the cells that changed. Distances come from one compiled Dijkstra
call for all robots (:class:`~gridmap.distance.DistanceFields`); a path is the shortest fine
path inside the corridor of the coarse one (:func:`~gridmap.refine.corridor_path`), so it never
crosses a cell that the fine grid does not let the robot stand on.

:class:`CoarsePathPlanner` is the same planner behind the agents' ``PathPlanner`` interface.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from gridmap.coarse import CoarseGraph
from gridmap.coarse_cells import block_cells_for
from gridmap.distance import DistanceFields
from gridmap.errors import PlanningError
from gridmap.planning import GridPlanner
from gridmap.refine import corridor_distances, corridor_path
from gridmap.traversability import Traversability
from protocol.grid import GridGeometry

__all__ = ["CoarsePathPlanner", "CoarsePlanner", "default_planning_cell_m"]

#: How far (m) :meth:`CoarsePlanner.nearest_passable` looks before it scans the whole grid.
_NEAR_M = 2.0


def default_planning_cell_m(robot_radius_m: float, resolution_m: float) -> float:
    """The block size used when none is given: the robot radius, in whole fine cells."""
    return block_cells_for(max(robot_radius_m, resolution_m), resolution_m) * resolution_m


class CoarsePlanner:
    """Inflated fine grid + block graph for one geometry, updated from map versions."""

    def __init__(
        self, geometry: GridGeometry, robot_radius_m: float, planning_cell_m: float | None = None
    ) -> None:
        """Plan for a robot of ``robot_radius_m`` on blocks of about ``planning_cell_m``.

        Args:
            geometry: the map's geometry.
            robot_radius_m: cells closer than this to an occupied cell are not passable.
            planning_cell_m: block side; None for :func:`default_planning_cell_m`. It is
                rounded down to whole fine cells (at least one).

        Raises:
            PlanningError: a negative radius or a block size that is not > 0.
        """
        res = geometry.resolution_m
        if planning_cell_m is None:
            planning_cell_m = default_planning_cell_m(robot_radius_m, res)
        self.geometry = geometry
        self.traversability = Traversability(geometry, robot_radius_m)
        self.coarse = CoarseGraph(
            geometry.height, geometry.width, block_cells_for(planning_cell_m, res), res
        )

    @property
    def planning_cell_m(self) -> float:
        """The block side actually used (a whole number of fine cells), metres."""
        return self.coarse.cell_m

    @property
    def passable(self) -> npt.NDArray[np.bool_]:
        """Read-only fine passable grid ``[iy, ix]`` of the last map version."""
        return self.traversability.passable

    def update(self, cells: npt.NDArray[np.int8]) -> list[tuple[slice, slice]]:
        """Bring the grids to a new map version; return the fine windows that changed."""
        windows = self.traversability.update(cells)
        if windows:
            self.coarse.update(self.traversability.passable, windows)
        return windows

    def nearest_passable(
        self, cell: tuple[int, int], *, max_distance_m: float = math.inf
    ) -> tuple[int, int] | None:
        """The passable cell nearest (Euclidean) to ``cell``, itself if passable.

        Looks in a window around the cell first and scans the whole grid only when the
        window holds nothing passable.

        Raises:
            PlanningError: the cell is off the grid.
        """
        geo, passable = self.geometry, self.traversability.passable
        ix, iy = int(cell[0]), int(cell[1])
        if not geo.contains(ix, iy):
            raise PlanningError(f"cell {cell} is off the {geo.width} x {geo.height} grid")
        if passable[iy, ix]:
            return ix, iy
        reach = math.ceil(min(max_distance_m, _NEAR_M) / geo.resolution_m)
        found = _nearest_in(passable, ix, iy, reach)
        if found is None and max_distance_m > _NEAR_M:
            found = _nearest_in(passable, ix, iy, max(geo.width, geo.height))
        if found is None:
            return None
        if math.hypot(found[0] - ix, found[1] - iy) * geo.resolution_m > max_distance_m:
            return None
        return found

    def start_cell(self, x_m: float, y_m: float) -> tuple[int, int] | None:
        """The passable cell nearest to a point (clamped onto the grid); None if none is."""
        geo = self.geometry
        ix, iy = geo.world_to_cell(x_m, y_m)
        ix, iy = min(max(ix, 0), geo.width - 1), min(max(iy, 0), geo.height - 1)
        return self.nearest_passable((ix, iy))

    def distances(self, starts: Sequence[tuple[int, int] | None]) -> DistanceFields:
        """Distance fields from every start cell, computed in one call."""
        return DistanceFields(self.coarse, starts)

    def refined_costs(
        self, fields: DistanceFields, start_index: int, goals: Sequence[tuple[int, int]]
    ) -> npt.NDArray[np.float64]:
        """Fine path lengths (m) from start number ``start_index`` to ``goals``, each through
        the corridor of its coarse path (one fine Dijkstra for all); ``inf`` if unreachable.

        Each is the length of a valid fine path, so never below the exact distance.
        """
        start = fields.starts[start_index]
        paths = fields.node_paths(start_index, goals)
        if start is None:
            return np.full(len(goals), np.inf)
        reachable = [i for i, p in enumerate(paths) if p is not None]
        result = np.full(len(goals), np.inf)
        if reachable:
            result[reachable] = corridor_distances(
                np.asarray(self.traversability.passable),
                self.coarse,
                [paths[i] or [] for i in reachable],
                start,
                [goals[i] for i in reachable],
            )
        return result

    def path(
        self, fields: DistanceFields, start_index: int, goal: tuple[int, int]
    ) -> list[tuple[int, int]] | None:
        """Fine cells from ``fields``' start number ``start_index`` to ``goal``, both included.

        Returns:
            The path, or None when the goal is not reachable.
        """
        start = fields.starts[start_index]
        nodes = fields.node_path(start_index, goal)
        if start is None or nodes is None:
            return None
        passable = self.traversability.passable
        for grow in (1, 3):
            cells = corridor_path(passable, self.coarse, nodes, start, goal, grow_blocks=grow)
            if cells is not None:
                return cells
        # Not reached in practice (every coarse edge stands for fine moves): the fine grid.
        fine = GridPlanner(np.asarray(passable), self.geometry.resolution_m)
        fine.distances_from(start)
        return fine.path_to(goal)


def _nearest_in(
    passable: npt.NDArray[np.bool_], ix: int, iy: int, reach: int
) -> tuple[int, int] | None:
    height, width = passable.shape
    r0, r1 = max(iy - reach, 0), min(iy + reach + 1, height)
    c0, c1 = max(ix - reach, 0), min(ix + reach + 1, width)
    window = passable[r0:r1, c0:c1]
    if not window.any():
        return None
    _, nearest = ndimage.distance_transform_edt(~window, return_indices=True)
    near_iy, near_ix = (int(v) for v in nearest[:, iy - r0, ix - c0])
    return near_ix + c0, near_iy + r0


class CoarsePathPlanner:
    """A vehicle's path planner (``agents.backend.PathPlanner``) on :class:`CoarsePlanner`.

    It keeps its grids between calls, so a map that changed a little is cheap to plan on.
    """

    def __init__(self, robot_radius_m: float, planning_cell_m: float | None = None) -> None:
        self.robot_radius_m = robot_radius_m
        self.planning_cell_m = planning_cell_m
        self._planner: CoarsePlanner | None = None

    def plan(
        self,
        cells: npt.NDArray[np.int8],
        geometry: GridGeometry,
        start_xy: tuple[float, float],
        goal_xy: tuple[float, float],
    ) -> list[tuple[float, float]] | None:
        """Start point, then the centres of the path's cells up to the goal cell."""
        if self._planner is None or self._planner.geometry != geometry:
            self._planner = CoarsePlanner(geometry, self.robot_radius_m, self.planning_cell_m)
        planner = self._planner
        planner.update(cells)
        start = planner.start_cell(*start_xy)
        goal = geometry.world_to_cell(*goal_xy)
        if start is None or not geometry.contains(*goal):
            return None
        fields = planner.distances([start])
        cells_path = planner.path(fields, 0, goal)
        if cells_path is None:
            return None
        return [start_xy, *(geometry.cell_to_world(ix, iy) for ix, iy in cells_path)]
