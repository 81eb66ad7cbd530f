"""Tests for coordinator.exploration: the planner switch, the exact and the coarse planner."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coordinator.allocation import NearestAllocator
from coordinator.coarse_iteration import CoarseIterationPlanner
from coordinator.errors import CoordinatorError
from coordinator.exact_iteration import ExactIterationPlanner
from coordinator.exploration import PLANNERS, ExplorationConfig, make_planner, plan_iteration
from coordinator.frontiers import Frontier, find_frontiers
from coordinator.iteration_plan import RobotState
from coordinator.staged_planner import frontier_goals as _goals
from gridmap.planning import GridPlanner, start_cell, traversable
from protocol.grid import UNKNOWN, GridGeometry
from sims.laser import LaserConfig, LaserScanner
from sims.worlds import load_world

COARSE = ExplorationConfig(planner="coarse")
EXACT = ExplorationConfig(planner="exact")


def explored(
    world: str, scans: int, seed: int = 0
) -> tuple[list[npt.NDArray[np.int8]], GridGeometry]:
    """Maps of ``world`` after each of ``scans`` laser scans from random open cells."""
    truth = load_world(world)
    geometry = truth.geometry
    free = np.argwhere(traversable(np.asarray(truth.cells), geometry, 0.4))
    rng = np.random.default_rng(seed)
    scanner = LaserScanner(LaserConfig())
    cells = np.full((geometry.height, geometry.width), UNKNOWN, dtype=np.int8)
    maps = []
    for _ in range(scans):
        iy, ix = free[rng.integers(len(free))]
        index, values = scanner.scan(truth, *geometry.cell_to_world(int(ix), int(iy)), 0.0)
        flat = cells.reshape(-1)
        flat[index] = np.maximum(flat[index], values)
        maps.append(cells.copy())
    return maps, geometry


def robots_on(cells: npt.NDArray[np.int8], geometry: GridGeometry, count: int) -> list[RobotState]:
    """``count`` robots on passable cells of ``cells``, spread over them."""
    free = np.argwhere(traversable(cells, geometry, 0.2))
    picks = free[np.linspace(0, len(free) - 1, count).astype(int)]
    return [
        RobotState(agent_id=f"ugv{i + 1}", kind="ugv", x_m=x, y_m=y)
        for i, (x, y) in enumerate(geometry.cell_to_world(int(c[1]), int(c[0])) for c in picks)
    ]


def test_the_coarse_planner_is_the_default() -> None:
    """Without a planner named, the coarse planner plans; "exact" names the fine-grid one."""
    assert ExplorationConfig().planner == "coarse"
    assert ExplorationConfig().planning_cell_m is None
    geometry = GridGeometry(width=4, height=4, resolution_m=0.1)
    assert isinstance(make_planner(geometry, ExplorationConfig()), CoarseIterationPlanner)
    assert isinstance(make_planner(geometry, EXACT), ExactIterationPlanner)
    assert sorted(PLANNERS) == ["coarse", "exact"]


def test_an_empty_file_gives_the_defaults(tmp_path: Path) -> None:
    """An empty TOML file gives the default config; planner and cell size load from TOML."""
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    assert ExplorationConfig.from_file(empty) == ExplorationConfig()
    chosen = tmp_path / "coarse.toml"
    chosen.write_text('planner = "coarse"\nplanning_cell_m = 0.3\n')
    assert ExplorationConfig.from_file(chosen) == ExplorationConfig(
        planner="coarse", planning_cell_m=0.3
    )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"planner": "astar"}, "planner must be one of"),
        ({"planning_cell_m": 0.0}, "planning_cell_m"),
    ],
)
def test_bad_planner_settings_are_rejected(kwargs: dict[str, object], message: str) -> None:
    """An unknown planner or a cell size that is not > 0 raises CoordinatorError."""
    with pytest.raises(CoordinatorError, match=message):
        ExplorationConfig(**kwargs)  # type: ignore[arg-type]


def test_the_exact_planner_plans_as_before() -> None:
    """The exact planner's costs are fine-grid Dijkstra from each robot's snapped cell."""
    maps, geometry = explored("room_with_corner", 3)
    cells = maps[-1]
    robots = robots_on(cells, geometry, 3)
    plan = plan_iteration(cells, geometry, robots, allocator=NearestAllocator(), config=EXACT)
    passable = traversable(cells, geometry, 0.2)
    assert list(plan.frontiers) == find_frontiers(cells, geometry, passable)
    grid = GridPlanner(passable, geometry.resolution_m)
    for row, robot in enumerate(robots):
        start = start_cell(grid, geometry, robot.x_m, robot.y_m)
        assert start is not None
        distances = grid.distances_from(start)
        expected = [distances[g.cell[1], g.cell[0]] for g in plan.problem.goals]
        np.testing.assert_array_equal(plan.problem.costs_m[row], expected)
    assert plan.planning_cell_m == geometry.resolution_m
    assert set(plan.timings_s) == {"grids", "frontiers", "costing", "allocation"}


@pytest.mark.parametrize("world", ["room_with_corner", "nav2_depot"])
def test_the_coarse_planner_agrees_with_the_exact_one(world: str) -> None:
    """Same frontiers and goals; costs within 10 % + 2 cells; reachability identical."""
    maps, geometry = explored(world, 4)
    cells = maps[-1]
    robots = robots_on(cells, geometry, 3)
    allocator = NearestAllocator()
    exact = plan_iteration(cells, geometry, robots, allocator=allocator, config=EXACT)
    coarse = plan_iteration(cells, geometry, robots, allocator=allocator, config=COARSE)
    assert coarse.frontiers == exact.frontiers
    assert coarse.problem.goals == exact.problem.goals
    a, b = coarse.problem.costs_m, exact.problem.costs_m
    np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b))
    finite = np.isfinite(b)
    assert np.all(np.abs(a[finite] - b[finite]) <= 0.1 * b[finite] + 2 * coarse.planning_cell_m)
    assert coarse.planning_cell_m == pytest.approx(0.2)


def test_the_chosen_paths_are_valid_on_the_fine_map() -> None:
    """Each robot's path to its goal starts at its cell, ends at the goal, stays passable."""
    maps, geometry = explored("nav2_depot", 4)
    cells = maps[-1]
    robots = robots_on(cells, geometry, 3)
    plan = plan_iteration(cells, geometry, robots, allocator=NearestAllocator(), config=COARSE)
    passable = traversable(cells, geometry, 0.2)
    planned = 0
    for row, robot in enumerate(robots):
        goal = plan.goal_for(robot.agent_id)
        path = plan.path_for(robot.agent_id)
        if goal is None:  # a robot in a pocket with no frontier reachable
            assert path is None
            continue
        planned += 1
        assert path is not None
        assert path[-1] == goal.cell
        for (ax, ay), (bx, by) in itertools.pairwise(path):
            assert passable[by, bx] and max(abs(bx - ax), abs(by - ay)) == 1
            if ax != bx and ay != by:
                assert passable[ay, bx] and passable[by, ax]
        length = sum(geometry.resolution_m * math.dist(p, q) for p, q in itertools.pairwise(path))
        cost = plan.problem.costs_m[row, plan.allocation.goal_of[robot.agent_id] or 0]
        assert length <= 1.15 * cost + 3 * plan.planning_cell_m
    assert planned >= 2


def test_a_kept_planner_plans_as_a_fresh_one() -> None:
    """Updating one coarse planner map after map gives the plans of a new planner per map."""
    maps, geometry = explored("aws_small_house", 5)
    kept = make_planner(geometry, COARSE)
    allocator = NearestAllocator()
    for cells in maps:
        robots = robots_on(cells, geometry, 2)
        a = kept.plan(cells, robots, allocator=allocator)
        b = make_planner(geometry, COARSE).plan(cells, robots, allocator=allocator)
        assert a.frontiers == b.frontiers
        np.testing.assert_allclose(a.problem.costs_m, b.problem.costs_m)
        assert a.allocation == b.allocation


def test_no_goal_means_no_path() -> None:
    """A fully known map has no frontier: no goal, no path, nothing reachable."""
    cells = np.zeros((20, 20), dtype=np.int8)
    geometry = GridGeometry(width=20, height=20, resolution_m=0.1)
    robots = [RobotState(agent_id="ugv1", kind="ugv", x_m=1.0, y_m=1.0)]
    for config in (ExplorationConfig(), COARSE):
        plan = plan_iteration(cells, geometry, robots, allocator=NearestAllocator(), config=config)
        assert not plan.any_reachable
        assert plan.path_for("ugv1") is None


@settings(max_examples=60, deadline=None)
@given(
    cells=st.lists(st.tuples(st.integers(0, 30), st.integers(0, 30)), min_size=1, max_size=30),
    black=st.lists(st.tuples(st.integers(0, 30), st.integers(0, 30)), max_size=10),
    radius=st.sampled_from([0.0, 0.1, 0.5, 0.7071067811865476, 1.0]),
)
def test_blacklist_filter_is_the_math_dist_rule(
    cells: list[tuple[int, int]], black: list[tuple[int, int]], radius: float
) -> None:
    """Goals are dropped exactly when math.dist to a blacklisted point is <= the radius."""
    geometry = GridGeometry(width=31, height=31, resolution_m=0.1)
    frontier = Frontier(id=0, cells=np.array(cells), centroid_xy=(0.0, 0.0), goals=tuple(cells))
    blacklist = [geometry.cell_to_world(*b) for b in black]
    kept = [g.cell for g in _goals([frontier], geometry, blacklist, radius)]
    expected = [
        c
        for c in cells
        if not any(math.dist(geometry.cell_to_world(*c), b) <= radius for b in blacklist)
    ]
    assert kept == expected
