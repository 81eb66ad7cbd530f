"""One exploration iteration: map -> frontiers -> costs -> allocation.

DESIGN.md "Iteration semantics": frontiers of the fused floor map are sampled into goals,
every robot's path cost to every goal is its shortest grid path for its radius, and an
:class:`~coordinator.allocation.Allocator` picks goals. Two planners do the costing, chosen
by :attr:`ExplorationConfig.planner` (registry :data:`PLANNERS`):

* ``"exact"``: Dijkstra on the fine grid, everything recomputed from each map (the planner
  the agents' :class:`gridmap.planning.GridPathPlanner` uses, so an agent drives the path
  whose length the coordinator costed);
* ``"coarse"``: one distance field per robot on the block graph of
  :mod:`gridmap.coarse_planner`, kept up to date from the cells that changed, with frontiers
  from :class:`~coordinator.frontier_tracker.FrontierTracker` (docs/planning.md has the measurements).

A planner object keeps its grids between iterations; :func:`plan_iteration` is the one-shot
form.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Allocation, AllocationProblem, Allocator, Goal
from coordinator.errors import CoordinatorError
from coordinator.frontier_tracker import FrontierTracker
from coordinator.frontiers import Frontier, find_frontiers
from gridmap.coarse_planner import CoarsePlanner
from gridmap.distance import DistanceFields
from gridmap.planning import GridPlanner, start_cell, traversable
from protocol.config import load_config
from protocol.grid import GridGeometry

__all__ = [
    "PLANNERS",
    "CoarseIterationPlanner",
    "ExactIterationPlanner",
    "ExplorationConfig",
    "IterationPlan",
    "IterationPlanner",
    "RobotState",
    "make_planner",
    "plan_iteration",
]

#: Fine cells ``(ix, iy)`` from a robot to its goal, or None.
CellPath = list[tuple[int, int]] | None


@dataclass(frozen=True, slots=True, kw_only=True)
class ExplorationConfig:
    """Frontier and costing parameters shared by the coordinator and the agents.

    Attributes:
        planner: ``"exact"`` (fine-grid Dijkstra) or ``"coarse"`` (block graph); see
            :data:`PLANNERS`.
        planning_cell_m: block side of the coarse planner; None derives it from the robot
            radius (:func:`gridmap.coarse_planner.default_planning_cell_m`). The exact
            planner ignores it.
    """

    robot_radius_m: float = 0.2
    min_frontier_cells: int = 3
    goal_spacing_m: float = 1.0
    snap_radius_m: float = 0.5
    blacklist_radius_m: float = 0.5
    planner: str = "coarse"
    planning_cell_m: float | None = None

    def __post_init__(self) -> None:
        for name in ("robot_radius_m", "goal_spacing_m", "snap_radius_m", "blacklist_radius_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise CoordinatorError(f"{name} must be a finite number >= 0, got {value}")
        if self.min_frontier_cells < 1:
            raise CoordinatorError(
                f"min_frontier_cells must be >= 1, got {self.min_frontier_cells}"
            )
        if self.planner not in PLANNERS:
            raise CoordinatorError(
                f"planner must be one of {sorted(PLANNERS)}, got {self.planner!r}"
            )
        cell = self.planning_cell_m
        if cell is not None and not (math.isfinite(cell) and cell > 0):
            raise CoordinatorError(
                f"planning_cell_m must be a finite number > 0 or None (from the robot "
                f"radius), got {cell}"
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


def _goals(
    frontiers: Sequence[Frontier],
    geometry: GridGeometry,
    blacklist_xy: Sequence[tuple[float, float]],
    radius_m: float,
) -> list[Goal]:
    """The frontiers' goals, less those within ``radius_m`` of a blacklisted point."""
    candidates = [
        (frontier.id, cell, geometry.cell_to_world(*cell))
        for frontier in frontiers
        for cell in frontier.goals
    ]
    banned: npt.NDArray[np.bool_] = np.zeros(len(candidates), dtype=bool)
    if candidates and blacklist_xy:
        xy = np.array([c[2] for c in candidates])
        black = np.asarray(blacklist_xy, dtype=np.float64)
        gap = np.hypot(xy[:, None, 0] - black[None, :, 0], xy[:, None, 1] - black[None, :, 1])
        banned = np.asarray((gap <= radius_m).any(axis=1))
        # Decide pairs at the boundary with math.dist itself, as the rule is written.
        for i in np.unique(np.argwhere(np.abs(gap - radius_m) <= 1e-9)[:, 0]):
            banned[i] = any(math.dist(candidates[i][2], b) <= radius_m for b in blacklist_xy)
    return [
        Goal(frontier_id=fid, cell=cell, xy_m=xy_m)
        for (fid, cell, xy_m), ban in zip(candidates, banned.tolist(), strict=True)
        if not ban
    ]


def _timings(*marks: float) -> dict[str, float]:
    parts = ("grids", "frontiers", "costing", "allocation")
    return {name: b - a for name, a, b in zip(parts, marks, marks[1:], strict=False)}


def _problem(
    robots: Sequence[RobotState], goals: list[Goal], costs: npt.NDArray[np.float64]
) -> AllocationProblem:
    return AllocationProblem(
        robot_ids=tuple(r.agent_id for r in robots),
        kinds=tuple(r.kind for r in robots),
        goals=tuple(goals),
        costs_m=costs,
    )


class ExactIterationPlanner:
    """Dijkstra on the fine grid, rebuilt from every map (the reference planner)."""

    name = "exact"

    def __init__(self, geometry: GridGeometry, config: ExplorationConfig) -> None:
        self.geometry = geometry
        self.config = config

    @property
    def planning_cell_m(self) -> float:
        """The map's resolution: this planner costs on the fine grid."""
        return self.geometry.resolution_m

    def plan(
        self,
        cells: npt.NDArray[np.int8],
        robots: Sequence[RobotState],
        *,
        allocator: Allocator,
        blacklist_xy: Sequence[tuple[float, float]] = (),
        extra_goals: Sequence[Goal] = (),
    ) -> IterationPlan:
        """Frontiers, goals, the robots x goals cost matrix and the allocation for one map."""
        geometry, config = self.geometry, self.config
        t0 = time.perf_counter()
        passable = traversable(cells, geometry, config.robot_radius_m)
        t1 = time.perf_counter()
        frontiers = find_frontiers(
            cells,
            geometry,
            passable,
            min_size_cells=config.min_frontier_cells,
            goal_spacing_m=config.goal_spacing_m,
            snap_radius_m=config.snap_radius_m,
        )
        t2 = time.perf_counter()
        goals = _goals(frontiers, geometry, blacklist_xy, config.blacklist_radius_m)
        goals.extend(extra_goals)
        costs = np.full((len(robots), len(goals)), np.inf)
        planner: GridPlanner | None = None
        starts: list[tuple[int, int] | None] = []
        if goals:
            planner = GridPlanner(passable, geometry.resolution_m)
            goal_ix = np.array([g.cell[0] for g in goals])
            goal_iy = np.array([g.cell[1] for g in goals])
            for row, robot in enumerate(robots):
                start = start_cell(planner, geometry, robot.x_m, robot.y_m)
                starts.append(start)
                if start is not None:
                    costs[row] = planner.distances_from(start)[goal_iy, goal_ix]
        t3 = time.perf_counter()
        problem = _problem(robots, goals, costs)
        allocation = allocator.allocate(problem)
        t4 = time.perf_counter()

        def route(row: int, goal: tuple[int, int]) -> CellPath:
            start = starts[row] if row < len(starts) else None
            if planner is None or start is None:
                return None
            planner.distances_from(start)
            return planner.path_to(goal)

        return IterationPlan(
            frontiers=tuple(frontiers),
            problem=problem,
            allocation=allocation,
            planning_cell_m=self.planning_cell_m,
            timings_s=_timings(t0, t1, t2, t3, t4),
            route=route,
        )


class CoarseIterationPlanner:
    """Distance fields on the block graph, grids and frontiers updated from map changes."""

    name = "coarse"

    def __init__(self, geometry: GridGeometry, config: ExplorationConfig) -> None:
        self.geometry = geometry
        self.config = config
        self.grids = CoarsePlanner(geometry, config.robot_radius_m, config.planning_cell_m)
        self.frontier_tracker = FrontierTracker(
            geometry,
            min_size_cells=config.min_frontier_cells,
            goal_spacing_m=config.goal_spacing_m,
            snap_radius_m=config.snap_radius_m,
        )
        self._frontiers: list[Frontier] = []

    @property
    def planning_cell_m(self) -> float:
        """The block side in use (a whole number of fine cells)."""
        return self.grids.planning_cell_m

    def plan(
        self,
        cells: npt.NDArray[np.int8],
        robots: Sequence[RobotState],
        *,
        allocator: Allocator,
        blacklist_xy: Sequence[tuple[float, float]] = (),
        extra_goals: Sequence[Goal] = (),
    ) -> IterationPlan:
        """Frontiers, goals, the robots x goals cost matrix and the allocation for one map."""
        geometry, config, grids = self.geometry, self.config, self.grids
        t0 = time.perf_counter()
        windows = grids.update(cells)
        t1 = time.perf_counter()
        if windows or not self._frontiers:
            self._frontiers = self.frontier_tracker.update(
                np.asarray(cells), np.asarray(grids.passable), windows
            )
        frontiers = self._frontiers
        t2 = time.perf_counter()
        goals = _goals(frontiers, geometry, blacklist_xy, config.blacklist_radius_m)
        goals.extend(extra_goals)
        starts = [grids.start_cell(r.x_m, r.y_m) for r in robots] if goals else []
        fields = grids.distances(starts) if goals else None
        costs = (
            fields.costs([g.cell for g in goals])
            if fields is not None
            else np.full((len(robots), len(goals)), np.inf)
        )
        if fields is not None:
            self._refine(fields, goals, costs)
        t3 = time.perf_counter()
        problem = _problem(robots, goals, costs)
        allocation = allocator.allocate(problem)
        t4 = time.perf_counter()

        def route(row: int, goal: tuple[int, int]) -> CellPath:
            return None if fields is None else grids.path(fields, row, goal)

        return IterationPlan(
            frontiers=tuple(frontiers),
            problem=problem,
            allocation=allocation,
            planning_cell_m=self.planning_cell_m,
            timings_s=_timings(t0, t1, t2, t3, t4),
            route=route,
        )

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


#: Goals within this share of the cheapest cost (plus cells) are measured on the fine grid.
_REFINE_REL, _REFINE_CELLS, _REFINE_MAX = 0.2, 4.0, 8

#: The costing planners by :attr:`ExplorationConfig.planner` name.
PLANNERS: dict[str, Callable[[GridGeometry, ExplorationConfig], IterationPlanner]] = {
    "exact": ExactIterationPlanner,
    "coarse": CoarseIterationPlanner,
}


def make_planner(geometry: GridGeometry, config: ExplorationConfig) -> IterationPlanner:
    """The planner ``config.planner`` names, for maps of ``geometry``."""
    return PLANNERS[config.planner](geometry, config)


def plan_iteration(
    cells: npt.NDArray[np.int8],
    geometry: GridGeometry,
    robots: Sequence[RobotState],
    *,
    allocator: Allocator,
    config: ExplorationConfig,
    blacklist_xy: Sequence[tuple[float, float]] = (),
    planner: IterationPlanner | None = None,
) -> IterationPlan:
    """Frontiers, goals, the robots x goals cost matrix and the allocation for one map.

    Pass the same ``planner`` (from :func:`make_planner`) every iteration to let it keep its
    grids; without one, a fresh planner of ``config.planner`` plans this map alone.
    """
    if planner is None:
        planner = make_planner(geometry, config)
    return planner.plan(cells, robots, allocator=allocator, blacklist_xy=blacklist_xy)
