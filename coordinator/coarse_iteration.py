"""The ``"coarse"`` iteration planner: distance fields on the block graph, kept up to date.

One distance field per robot on the block graph of :mod:`gridmap.coarse_planner`, whose
grids follow the cells that changed, with frontiers from
:class:`~coordinator.frontiers.FrontierTracker` (docs/planning.md has the measurements). The
goals an allocator may choose between are measured again on the fine grid.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Goal
from coordinator.frontier_tracker import FrontierTracker
from coordinator.frontiers import Frontier
from coordinator.iteration_plan import CellPath, RobotState
from coordinator.staged_planner import StagedPlanner
from gridmap.coarse_planner import CoarsePlanner
from gridmap.distance import DistanceFields
from protocol.grid import GridGeometry

if TYPE_CHECKING:
    from coordinator.exploration import ExplorationConfig

__all__ = ["CoarseIterationPlanner"]

#: Goals within this share of the cheapest cost (plus cells) are measured on the fine grid.
_REFINE_REL, _REFINE_CELLS, _REFINE_MAX = 0.2, 4.0, 8

#: The fine windows ``(rows, columns)`` of the map that changed since the last plan.
Windows = list[tuple[slice, slice]]


class CoarseIterationPlanner(StagedPlanner[Windows]):
    """Distance fields on the block graph, grids and frontiers updated from map changes."""

    name = "coarse"

    def __init__(self, geometry: GridGeometry, config: ExplorationConfig) -> None:
        super().__init__(geometry, config)
        self.grids = CoarsePlanner(geometry, config.robot_radius_m, config.planning_cell_m)
        self.frontier_tracker = FrontierTracker(
            geometry,
            min_size_cells=config.min_frontier_cells(geometry.resolution_m),
            goal_spacing_m=config.goal_spacing_m,
            snap_radius_m=config.snap_radius_m,
        )
        self._frontiers: list[Frontier] = []

    @property
    def planning_cell_m(self) -> float:
        """The block side in use (a whole number of fine cells)."""
        return self.grids.planning_cell_m

    def _prepare(self, cells: npt.NDArray[np.int8]) -> Windows:
        """Bring the grids to this map; the fine windows that changed."""
        return self.grids.update(cells)

    def _find_frontiers(self, cells: npt.NDArray[np.int8], grids: Windows) -> Sequence[Frontier]:
        """The frontiers, updated where the map changed (kept when nothing did)."""
        if grids or not self._frontiers:
            self._frontiers = self.frontier_tracker.update(
                np.asarray(cells), np.asarray(self.grids.passable), grids
            )
        return self._frontiers

    def _cost(
        self, robots: Sequence[RobotState], goals: list[Goal], grids: Windows
    ) -> tuple[npt.NDArray[np.float64], Callable[[int, tuple[int, int]], CellPath]]:
        """Block-graph distance fields, the nearly cheapest goals refined on the fine grid."""
        planner = self.grids
        starts = [planner.start_cell(r.x_m, r.y_m) for r in robots] if goals else []
        fields = planner.distances(starts) if goals else None
        costs = (
            fields.costs([g.cell for g in goals])
            if fields is not None
            else np.full((len(robots), len(goals)), np.inf)
        )
        if fields is not None:
            self._refine(fields, goals, costs)

        def route(row: int, goal: tuple[int, int]) -> CellPath:
            return None if fields is None else planner.path(fields, row, goal)

        return costs, route

    def _refine(
        self, fields: DistanceFields, goals: list[Goal], costs: npt.NDArray[np.float64]
    ) -> None:
        """Replace each robot's nearly cheapest costs by fine corridor path lengths.

        Block-graph costs are within about 10 % + 2 cells of the fine distances (see
        tests/gridmap/test_planning_coarse.py); goals that close to a robot's cheapest are
        the ones an allocator may choose between, so they are measured on the fine grid.
        """
        cell = self.planning_cell_m
        for row in range(costs.shape[0]):
            finite = np.isfinite(costs[row])
            if not finite.any():
                continue
            low = float(costs[row][finite].min())
            near = np.flatnonzero(costs[row] <= low + _REFINE_REL * low + _REFINE_CELLS * cell)
            near = near[np.argsort(costs[row, near], kind="stable")][:_REFINE_MAX]
            refined = self.grids.refined_costs(fields, row, [goals[i].cell for i in near])
            costs[row, near] = np.where(np.isfinite(refined), refined, costs[row, near])
