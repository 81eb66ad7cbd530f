"""One exploration iteration as a pure function: map -> frontiers -> costs -> allocation.

DESIGN.md "Iteration semantics": frontiers of the fused floor map are sampled into goals,
every robot's path cost to every goal is its shortest grid path for its radius, and an
:class:`~coordinator.allocation.Allocator` picks goals. The same planner code serves the
agents (:class:`gridmap.planning.GridPathPlanner`), so an agent drives the path whose length
the coordinator costed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Allocation, AllocationProblem, Allocator, Goal
from coordinator.errors import CoordinatorError
from coordinator.frontiers import Frontier, find_frontiers
from gridmap.planning import GridPlanner, start_cell, traversable
from protocol.config import load_config
from protocol.grid import GridGeometry


@dataclass(frozen=True, slots=True, kw_only=True)
class ExplorationConfig:
    """Frontier and costing parameters shared by the coordinator and the agents."""

    robot_radius_m: float = 0.2
    min_frontier_cells: int = 3
    goal_spacing_m: float = 1.0
    snap_radius_m: float = 0.5
    blacklist_radius_m: float = 0.5

    def __post_init__(self) -> None:
        for name in ("robot_radius_m", "goal_spacing_m", "snap_radius_m", "blacklist_radius_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise CoordinatorError(f"{name} must be a finite number >= 0, got {value}")
        if self.min_frontier_cells < 1:
            raise CoordinatorError(
                f"min_frontier_cells must be >= 1, got {self.min_frontier_cells}"
            )

    @classmethod
    def from_file(cls, path: str | Path) -> ExplorationConfig:
        """Load from a TOML file of field names (missing keys keep their defaults)."""
        return load_config(cls, path)


@dataclass(frozen=True, slots=True, kw_only=True)
class RobotState:
    """A robot as the allocator sees it."""

    agent_id: str
    kind: str
    x_m: float
    y_m: float


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class IterationPlan:
    """What one iteration decided."""

    frontiers: tuple[Frontier, ...]
    problem: AllocationProblem
    allocation: Allocation

    def goal_for(self, agent_id: str) -> Goal | None:
        """The goal assigned to ``agent_id``, if any."""
        index = self.allocation.goal_of.get(agent_id)
        return None if index is None else self.problem.goals[index]

    @property
    def any_reachable(self) -> bool:
        """Whether some robot can reach some goal."""
        return bool(np.isfinite(self.problem.costs_m).any())


def plan_iteration(
    cells: npt.NDArray[np.int8],
    geometry: GridGeometry,
    robots: Sequence[RobotState],
    *,
    allocator: Allocator,
    config: ExplorationConfig,
    blacklist_xy: Sequence[tuple[float, float]] = (),
) -> IterationPlan:
    """Frontiers, goals, the robots x goals cost matrix and the allocation for one map."""
    passable = traversable(cells, geometry, config.robot_radius_m)
    frontiers = find_frontiers(
        cells,
        geometry,
        passable,
        min_size_cells=config.min_frontier_cells,
        goal_spacing_m=config.goal_spacing_m,
        snap_radius_m=config.snap_radius_m,
    )
    goals: list[Goal] = []
    for frontier in frontiers:
        for cell in frontier.goals:
            xy = geometry.cell_to_world(*cell)
            if any(math.dist(xy, b) <= config.blacklist_radius_m for b in blacklist_xy):
                continue
            goals.append(Goal(frontier_id=frontier.id, cell=cell, xy_m=xy))
    costs = np.full((len(robots), len(goals)), np.inf)
    if goals:
        planner = GridPlanner(passable, geometry.resolution_m)
        goal_ix = np.array([g.cell[0] for g in goals])
        goal_iy = np.array([g.cell[1] for g in goals])
        for row, robot in enumerate(robots):
            start = start_cell(planner, geometry, robot.x_m, robot.y_m)
            if start is not None:
                costs[row] = planner.distances_from(start)[goal_iy, goal_ix]
    problem = AllocationProblem(
        robot_ids=tuple(r.agent_id for r in robots),
        kinds=tuple(r.kind for r in robots),
        goals=tuple(goals),
        costs_m=costs,
    )
    return IterationPlan(
        frontiers=tuple(frontiers), problem=problem, allocation=allocator.allocate(problem)
    )
