"""The coarse iteration planner decides what its simple reference decides, plan for plan.

The reference runs Dijkstra on every id of the block graph, makes every goal afresh and
builds each corridor's fine graph from an edge list: what the planner did before its
building-scale speed-ups. Both plan a sequence of growing maps (laser scans of a built-in
world) for robots on random cells.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

import gridmap.refine
from coordinator.allocation import NearestAllocator
from coordinator.coarse_iteration import CoarseIterationPlanner
from coordinator.exploration import ExplorationConfig
from coordinator.iteration_plan import IterationPlan, RobotState
from gridmap.coarse_planner import CoarsePlanner
from gridmap.distance import DistanceFields
from gridmap.planning import traversable
from tests.coordinator.test_exploration_planner import explored
from tests.gridmap.test_distance_compact import EveryId
from tests.gridmap.test_refine_graph import _edge_list_graph


class _EveryIdGrids(CoarsePlanner):
    def distances(self, starts: Sequence[tuple[int, int] | None]) -> DistanceFields:
        return EveryId(self.coarse, starts)


def _reference(geometry: Any, config: ExplorationConfig) -> CoarseIterationPlanner:
    planner = CoarseIterationPlanner(geometry, config)
    planner.grids = _EveryIdGrids(geometry, config.robot_radius_m, config.planning_cell_m)
    planner.goal_cache = None
    return planner


def _edge_list_fine_graph(
    passable: npt.NDArray[np.bool_], flat: npt.NDArray[np.int64], resolution_m: float
) -> Any:
    graph = _edge_list_graph(passable, flat, resolution_m).tocsr()
    graph.sort_indices()
    return graph


def _decided(plan: IterationPlan) -> tuple[Any, ...]:
    """Frontiers, goals, costs (bit for bit), allocation and every robot's route to each of
    its three cheapest goals."""
    costs = plan.problem.costs_m
    routes = []
    for row in range(costs.shape[0]):
        finite = np.flatnonzero(np.isfinite(costs[row]))
        for j in finite[np.argsort(costs[row, finite], kind="stable")][:3].tolist():
            assert plan.route is not None
            route = plan.route(row, plan.problem.goals[j].cell)
            routes.append((row, j, None if route is None else tuple(route)))
    return (
        plan.frontiers,
        plan.problem.goals,
        costs.tobytes(),
        sorted(plan.allocation.goal_of.items()),
        routes,
    )


@pytest.mark.parametrize(("world", "seed"), [("aws_small_house", 0), ("nav2_depot", 1)])
def test_planner_plans_as_its_reference(
    world: str, seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Same frontiers, goals, costs, allocation and routes on every map of a growing run."""
    maps, geometry = explored(world, 8, seed)
    config = ExplorationConfig(planner="coarse")
    rng = np.random.default_rng(seed)
    runs: list[list[tuple[Any, ...]]] = []
    for make in (CoarseIterationPlanner, _reference):
        if make is _reference:
            monkeypatch.setattr(gridmap.refine, "_fine_graph", _edge_list_fine_graph)
        planner, decided = make(geometry, config), []
        for cells in maps:
            free = np.argwhere(traversable(cells, geometry, config.robot_radius_m))
            picks = free[np.random.default_rng(rng.integers(1 << 30)).integers(len(free), size=3)]
            robots = [
                RobotState(agent_id=f"ugv{i}", kind="ugv", x_m=x, y_m=y)
                for i, (x, y) in enumerate(
                    geometry.cell_to_world(int(c[1]), int(c[0])) for c in picks
                )
            ]
            decided.append(_decided(planner.plan(cells, robots, allocator=NearestAllocator())))
        runs.append(decided)
        rng = np.random.default_rng(seed)  # the same robots for the reference
    assert runs[0] == runs[1]


def test_goal_points_are_the_cell_centres_bit_for_bit() -> None:
    """Every goal's point is ``cell_to_world`` of its cell, also for goals lent by a cache."""
    maps, geometry = explored("aws_small_house", 6, 2)
    planner = CoarseIterationPlanner(geometry, ExplorationConfig(planner="coarse"))
    robots = [RobotState(agent_id="ugv0", kind="ugv", x_m=0.0, y_m=0.0)]
    for cells in maps:
        plan = planner.plan(cells, robots, allocator=NearestAllocator())
        assert plan.problem.goals
        for goal in plan.problem.goals:
            assert goal.xy_m == geometry.cell_to_world(*goal.cell)
