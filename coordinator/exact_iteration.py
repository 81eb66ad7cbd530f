"""The ``"exact"`` iteration planner: Dijkstra on the fine grid, rebuilt from every map.

The reference planner: it costs with the planner the agents' own
:class:`gridmap.planning.GridPathPlanner` uses, so an agent drives the path whose length the
coordinator costed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Goal
from coordinator.frontiers import Frontier, find_frontiers
from coordinator.iteration_plan import CellPath, RobotState
from coordinator.staged_planner import StagedPlanner
from gridmap.planning import GridPlanner, start_cell, traversable

__all__ = ["ExactIterationPlanner"]


class ExactIterationPlanner(StagedPlanner[npt.NDArray[np.bool_]]):
    """Dijkstra on the fine grid, rebuilt from every map (the reference planner)."""

    name = "exact"

    @property
    def planning_cell_m(self) -> float:
        """The map's resolution: this planner costs on the fine grid."""
        return self.geometry.resolution_m

    def _prepare(self, cells: npt.NDArray[np.int8]) -> npt.NDArray[np.bool_]:
        """The cells the robot's footprint fits in."""
        return traversable(cells, self.geometry, self.config.robot_radius_m)

    def _find_frontiers(
        self, cells: npt.NDArray[np.int8], grids: npt.NDArray[np.bool_]
    ) -> Sequence[Frontier]:
        """The frontiers of this map, found from scratch."""
        config = self.config
        return find_frontiers(
            cells,
            self.geometry,
            grids,
            min_size_cells=config.min_frontier_cells(self.geometry.resolution_m),
            goal_spacing_m=config.goal_spacing_m,
            snap_radius_m=config.snap_radius_m,
        )

    def _cost(
        self, robots: Sequence[RobotState], goals: list[Goal], grids: npt.NDArray[np.bool_]
    ) -> tuple[npt.NDArray[np.float64], Callable[[int, tuple[int, int]], CellPath]]:
        """One Dijkstra per robot on the fine grid; the route walks it back."""
        geometry = self.geometry
        costs = np.full((len(robots), len(goals)), np.inf)
        planner: GridPlanner | None = None
        starts: list[tuple[int, int] | None] = []
        if goals:
            planner = GridPlanner(grids, geometry.resolution_m)
            goal_ix = np.array([g.cell[0] for g in goals])
            goal_iy = np.array([g.cell[1] for g in goals])
            for row, robot in enumerate(robots):
                start = start_cell(planner, geometry, robot.x_m, robot.y_m)
                starts.append(start)
                if start is not None:
                    costs[row] = planner.distances_from(start)[goal_iy, goal_ix]

        def route(row: int, goal: tuple[int, int]) -> CellPath:
            start = starts[row] if row < len(starts) else None
            if planner is None or start is None:
                return None
            planner.distances_from(start)
            return planner.path_to(goal)

        return costs, route
