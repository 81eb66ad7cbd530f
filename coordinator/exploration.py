"""One exploration iteration: map -> frontiers -> costs -> allocation; which planner does it.

DESIGN.md "Iteration semantics": frontiers of the fused floor map are sampled into goals,
every robot's path cost to every goal is its shortest grid path for its radius, and an
:class:`~coordinator.allocation.Allocator` picks goals. This module holds the parameters
(:class:`ExplorationConfig`) and the registry of planners that do the costing, chosen by
:attr:`ExplorationConfig.planner` (:data:`PLANNERS`):

* ``"exact"`` (:mod:`coordinator.exact_iteration`): Dijkstra on the fine grid, everything
  recomputed from each map (the planner the agents' :class:`gridmap.planning.GridPathPlanner`
  uses, so an agent drives the path whose length the coordinator costed);
* ``"coarse"`` (:mod:`coordinator.coarse_iteration`): one distance field per robot on the
  block graph of :mod:`gridmap.coarse_planner`, kept up to date from the cells that changed,
  with frontiers from :class:`~coordinator.frontier_tracker.FrontierTracker` (docs/planning.md has
  the measurements).

What a plan holds and the planners' protocol are :mod:`coordinator.iteration_plan`'s; the
stages both planners share are :mod:`coordinator.staged_planner`'s. A planner object keeps
its grids between iterations; :func:`plan_iteration` is the one-shot form.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Allocator
from coordinator.coarse_iteration import CoarseIterationPlanner
from coordinator.errors import CoordinatorError
from coordinator.exact_iteration import ExactIterationPlanner
from coordinator.iteration_plan import IterationPlan, IterationPlanner, RobotState
from protocol.config import load_config
from protocol.grid import GridGeometry

__all__ = ["PLANNERS", "ExplorationConfig", "make_planner", "plan_iteration"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ExplorationConfig:
    """Frontier and costing parameters shared by the coordinator and the agents.

    Attributes:
        planner: ``"exact"`` (fine-grid Dijkstra) or ``"coarse"`` (block graph); see
            :data:`PLANNERS`.
        planning_cell_m: block side of the coarse planner; None derives it from the robot
            radius (:func:`gridmap.coarse_planner.default_planning_cell_m`). The exact
            planner ignores it.
        min_frontier_m: the shortest frontier that becomes a goal, in metres: a frontier of
            fewer than :meth:`min_frontier_cells` cells is dropped (a gap in a dotted wall, a
            slit between shelves). A count of cells would mean 9 cm on a 0.03 m map and 30 cm
            on a 0.1 m one; explore_lite's ``min_frontier_size`` is in metres for the same
            reason, scaled by the map's resolution (its changelog, 2.1.1). 0.3 m is the three
            cells of the 0.1 m built-in maps.
    """

    robot_radius_m: float = 0.2
    min_frontier_m: float = 0.3
    goal_spacing_m: float = 1.0
    snap_radius_m: float = 0.5
    blacklist_radius_m: float = 0.5
    planner: str = "coarse"
    planning_cell_m: float | None = None

    def __post_init__(self) -> None:
        for name in (
            "robot_radius_m", "min_frontier_m", "goal_spacing_m", "snap_radius_m",
            "blacklist_radius_m",
        ):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise CoordinatorError(f"{name} must be a finite number >= 0, got {value}")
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

    def min_frontier_cells(self, resolution_m: float) -> int:
        """The fewest cells a frontier of a map of ``resolution_m`` needs (at least 1)."""
        # Rounded first: 0.3 / 0.03 is 10.000000000000002 in floats, and means 10 cells.
        return max(1, math.ceil(round(self.min_frontier_m / resolution_m, 6)))

    @classmethod
    def from_file(cls, path: str | Path) -> ExplorationConfig:
        """Load from a TOML file of field names (missing keys keep their defaults)."""
        return load_config(cls, path)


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
