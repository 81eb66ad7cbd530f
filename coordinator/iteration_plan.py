"""What one exploration iteration decides, and the protocol of the planners that decide it.

An :class:`IterationPlanner` turns the fused floor map and the robots' positions
(:class:`RobotState`) into an :class:`IterationPlan`: the frontiers, the allocation problem
(robots x goals path costs) and the allocation an
:class:`~coordinator.allocation.Allocator` chose. The implementations are registered in
:data:`coordinator.exploration.PLANNERS`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Allocation, AllocationProblem, Allocator, Goal
from coordinator.frontiers import Frontier

__all__ = ["CellPath", "IterationPlan", "IterationPlanner", "RobotState"]

#: Fine cells ``(ix, iy)`` from a robot to its goal, or None.
CellPath = list[tuple[int, int]] | None


@dataclass(frozen=True, slots=True, kw_only=True)
class RobotState:
    """A robot as the allocator sees it."""

    agent_id: str
    kind: str
    x_m: float
    y_m: float


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class IterationPlan:
    """What one iteration decided.

    Attributes:
        planning_cell_m: cell size the costs were computed on (the map's resolution for the
            exact planner).
        timings_s: wall time of the parts: ``grids`` (traversability and planning graph),
            ``frontiers``, ``costing`` (distance fields and the cost matrix), ``allocation``.
    """

    frontiers: tuple[Frontier, ...]
    problem: AllocationProblem
    allocation: Allocation
    planning_cell_m: float = 0.0
    timings_s: dict[str, float] = field(default_factory=dict)
    route: Callable[[int, tuple[int, int]], CellPath] | None = field(default=None, repr=False)
    #: Goal indices that are no frontier (a UGV's place to watch a MAV from): they do not
    #: keep a run going.
    watch_goals: frozenset[int] = frozenset()

    def goal_for(self, agent_id: str) -> Goal | None:
        """The goal assigned to ``agent_id``, if any."""
        index = self.allocation.goal_of.get(agent_id)
        return None if index is None else self.problem.goals[index]

    def path_for(self, agent_id: str) -> CellPath:
        """Fine cells from the robot to its goal, from the distance field already computed.

        Every cell is passable for the robot on the map the plan was made on; None when the
        robot has no goal.
        """
        goal = self.goal_for(agent_id)
        if goal is None or self.route is None:
            return None
        return self.route(self.problem.robot_ids.index(agent_id), goal.cell)

    @property
    def any_reachable(self) -> bool:
        """Whether some robot can reach some frontier's goal (of either layer)."""
        costs = self.problem.costs_m
        if self.watch_goals:
            keep = [j for j in range(costs.shape[1]) if j not in self.watch_goals]
            costs = costs[:, keep]
        return bool(np.isfinite(costs).any())


class IterationPlanner(Protocol):
    """Plans iterations on one map geometry, keeping what it can between them."""

    name: str

    @property
    def planning_cell_m(self) -> float:
        """Cell size (m) the costs are computed on."""
        ...

    def plan(
        self,
        cells: npt.NDArray[np.int8],
        robots: Sequence[RobotState],
        *,
        allocator: Allocator,
        blacklist_xy: Sequence[tuple[float, float]] = (),
        extra_goals: Sequence[Goal] = (),
    ) -> IterationPlan:
        """Frontiers, goals, the robots x goals cost matrix and the allocation.

        ``extra_goals`` are costed after the frontiers' goals (the team planner's places
        from which a UGV watches a MAV, Eq. 7 of Dewan et al. 2013).
        """
        ...
