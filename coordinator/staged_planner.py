"""The stages every iteration planner runs: grids, frontiers, goals, costs, allocation.

The planners of :data:`coordinator.exploration.PLANNERS` differ in how they build their
grids, find frontiers and cost paths; turning frontiers into goals (less the blacklisted
ones), allocating on the cost matrix and timing the stages is the same for all of them and
lives here, in :class:`StagedPlanner`.
"""

from __future__ import annotations

import itertools
import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Generic, TypeVar

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from coordinator.allocation import AllocationProblem, Allocator, Goal
from coordinator.frontiers import Frontier
from coordinator.iteration_plan import CellPath, IterationPlan, RobotState
from protocol.grid import GridGeometry

if TYPE_CHECKING:
    from coordinator.exploration import ExplorationConfig

__all__ = ["StagedPlanner", "frontier_goals"]

#: How much farther than the blacklist radius the tree looks (its distances are rounded
#: differently from ``np.hypot``'s; the pairs it finds are measured again).
_TREE_MARGIN_M = 1e-6

#: What a planner's grids stage hands on to its frontier and costing stages.
Grids = TypeVar("Grids")


def frontier_goals(
    frontiers: Sequence[Frontier],
    geometry: GridGeometry,
    blacklist_xy: Sequence[tuple[float, float]],
    radius_m: float,
    *,
    cache: dict[tuple[int, tuple[int, int]], Goal] | None = None,
) -> list[Goal]:
    """The frontiers' goals, less those within ``radius_m`` of a blacklisted point.

    ``cache`` (frontier id and cell to goal) lends goals made by an earlier call and is
    left holding this call's goals: most frontiers are the same from one map to the next.
    """
    cells = [(frontier.id, cell) for frontier in frontiers for cell in frontier.goals]
    at = np.array([cell for _, cell in cells], dtype=np.int64).reshape(-1, 2)
    # cell_to_world's arithmetic, in float64 for every goal at once.
    xy = np.empty((len(cells), 2))
    xy[:, 0] = geometry.origin_x_m + (at[:, 0] + 0.5) * geometry.resolution_m
    xy[:, 1] = geometry.origin_y_m + (at[:, 1] + 0.5) * geometry.resolution_m
    banned: npt.NDArray[np.bool_] = np.zeros(len(cells), dtype=bool)
    if cells and blacklist_xy:
        black = np.asarray(blacklist_xy, dtype=np.float64)
        # Only pairs the tree finds near (a margin over the radius) are measured, each as
        # the whole goals x blacklist matrix would measure it: the blacklist grows by a
        # point an iteration, the matrix with it.
        near = cKDTree(black).query_ball_point(xy, radius_m + _TREE_MARGIN_M)
        counts = np.fromiter((len(n) for n in near), dtype=np.int64, count=len(near))
        goal = np.repeat(np.arange(len(near)), counts)
        point = np.fromiter(itertools.chain.from_iterable(near), np.int64, int(counts.sum()))
        gap = np.hypot(xy[goal, 0] - black[point, 0], xy[goal, 1] - black[point, 1])
        banned[goal[gap <= radius_m]] = True
        # Decide pairs at the boundary with math.dist itself, as the rule is written.
        for i in np.unique(goal[np.abs(gap - radius_m) <= 1e-9]):
            here = (float(xy[i, 0]), float(xy[i, 1]))
            banned[i] = any(math.dist(here, b) <= radius_m for b in blacklist_xy)
    lent = cache if cache is not None else {}
    made: dict[tuple[int, tuple[int, int]], Goal] = {}
    goals: list[Goal] = []
    for key, (x_m, y_m), ban in zip(cells, xy.tolist(), banned.tolist(), strict=True):
        if ban:
            continue
        found = lent.get(key)
        if found is None:
            found = Goal(frontier_id=key[0], cell=key[1], xy_m=(x_m, y_m))
        made[key] = found
        goals.append(found)
    if cache is not None:
        cache.clear()
        cache.update(made)
    return goals


def _timings(*marks: float) -> dict[str, float]:
    parts = ("grids", "frontiers", "costing", "allocation")
    return {name: b - a for name, a, b in zip(parts, marks, marks[1:], strict=False)}


class StagedPlanner(ABC, Generic[Grids]):
    """An iteration planner made of three stages: grids, frontiers and costing.

    Subclasses implement the stages; :meth:`plan` runs them, adds the goals, allocates and
    times each part (:attr:`IterationPlan.timings_s`).
    """

    def __init__(self, geometry: GridGeometry, config: ExplorationConfig) -> None:
        self.geometry = geometry
        self.config = config
        #: Goals of the last plan by frontier id and cell, lent to the next plan (None:
        #: every plan makes its goals afresh).
        self.goal_cache: dict[tuple[int, tuple[int, int]], Goal] | None = {}

    @property
    @abstractmethod
    def planning_cell_m(self) -> float:
        """Cell size (m) the costs are computed on."""

    @abstractmethod
    def _prepare(self, cells: npt.NDArray[np.int8]) -> Grids:
        """The grids stage: whatever the frontier and costing stages need of this map."""

    @abstractmethod
    def _find_frontiers(self, cells: npt.NDArray[np.int8], grids: Grids) -> Sequence[Frontier]:
        """The frontiers of this map."""

    @abstractmethod
    def _cost(
        self, robots: Sequence[RobotState], goals: list[Goal], grids: Grids
    ) -> tuple[npt.NDArray[np.float64], Callable[[int, tuple[int, int]], CellPath]]:
        """The robots x goals path costs (inf: unreachable) and the plan's route (fine cells
        from the robot of a row to a goal cell)."""

    def plan(
        self,
        cells: npt.NDArray[np.int8],
        robots: Sequence[RobotState],
        *,
        allocator: Allocator,
        blacklist_xy: Sequence[tuple[float, float]] = (),
        extra_goals: Sequence[Goal] = (),
    ) -> IterationPlan:
        """Frontiers, goals, the robots x goals cost matrix and the allocation for one map.

        ``extra_goals`` are costed after the frontiers' goals (the team planner's places
        from which a UGV watches a MAV, Eq. 7 of Dewan et al. 2013).
        """
        t0 = time.perf_counter()
        grids = self._prepare(cells)
        t1 = time.perf_counter()
        frontiers = self._find_frontiers(cells, grids)
        t2 = time.perf_counter()
        goals = frontier_goals(
            frontiers,
            self.geometry,
            blacklist_xy,
            self.config.blacklist_radius_m,
            cache=self.goal_cache,
        )
        goals.extend(extra_goals)
        costs, route = self._cost(robots, goals, grids)
        t3 = time.perf_counter()
        problem = AllocationProblem(
            robot_ids=tuple(r.agent_id for r in robots),
            kinds=tuple(r.kind for r in robots),
            goals=tuple(goals),
            costs_m=costs,
        )
        allocation = allocator.allocate(problem)
        t4 = time.perf_counter()
        return IterationPlan(
            frontiers=tuple(frontiers),
            problem=problem,
            allocation=allocation,
            planning_cell_m=self.planning_cell_m,
            timings_s=_timings(t0, t1, t2, t3, t4),
            route=route,
        )
