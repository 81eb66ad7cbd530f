"""Environments, visibility, metric completion and the plan for inspection problems."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coordinator.errors import WatchmanError
from coordinator.watchman import (
    Camera,
    DepotMode,
    GridEnvironment,
    InspectionProblem,
    MilpSolver,
    PolygonEnvironment,
    RoutingSolver,
    Viewpoint,
    brute_force_gtsp,
    grid_viewpoints,
    load_problem,
    make_solver,
    plan_inspection,
    random_problem,
    reduce_to_gtsp,
)
from coordinator.watchman.environment import traverse_cells
from coordinator.watchman.problem import sees
from protocol.grid import OCCUPIED, GridGeometry

EXAMPLES = Path(__file__).resolve().parents[3] / "examples" / "watchman"
SQUARE = ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0))
BLOCK = ((1.5, 1.0), (2.5, 1.0), (2.5, 3.0), (1.5, 3.0))


def _room() -> PolygonEnvironment:
    return PolygonEnvironment(outer=SQUARE, holes=(BLOCK,))


def test_obstacle_blocks_line_of_sight() -> None:
    """A hole between viewpoint and target blocks the view; a clear line does not."""
    env = _room()
    v = Viewpoint(x_m=0.5, y_m=2.0)
    assert not sees(env, Camera(), v, (3.5, 2.0))
    assert sees(env, Camera(), v, (0.5, 3.5))


def test_range_and_field_of_view_limit_visibility() -> None:
    """Targets beyond range or outside the field of view are not seen."""
    env = PolygonEnvironment(outer=SQUARE)
    v = Viewpoint(x_m=0.5, y_m=0.5, heading_rad=0.0)
    assert not sees(env, Camera(range_m=1.0), v, (3.0, 0.5))
    narrow = Camera(fov_rad=math.radians(60))
    assert sees(env, narrow, v, (3.0, 0.9))
    assert not sees(env, narrow, v, (0.5, 3.0))


def test_grid_traversal_visits_both_cells_at_a_corner() -> None:
    """A diagonal through a cell corner includes both side cells (no diagonal leaks)."""
    g = GridGeometry(width=3, height=3, resolution_m=1.0)
    cells = traverse_cells(g, (0.5, 0.5), (2.5, 2.5))
    assert (1, 0) in cells and (0, 1) in cells and (2, 2) in cells


def test_grid_wall_blocks_segment() -> None:
    """On an occupancy grid a segment through an occupied cell is blocked."""
    cells = np.zeros((3, 3), dtype=np.int8)
    cells[:, 1] = OCCUPIED
    env = GridEnvironment(cells=cells, geometry=GridGeometry(width=3, height=3, resolution_m=1.0))
    assert not env.segment_free((0.5, 0.5), (2.5, 0.5))
    assert env.segment_free((0.5, 0.5), (0.5, 2.5))
    assert env.segment_free((0.5, 0.5), (1.2, 0.5), ignore_end=True)


def test_metric_completion_routes_around_obstacle() -> None:
    """Shortest paths bend at obstacle corners: the length matches the geometry."""
    env = _room()
    problem = InspectionProblem(
        environment=env,
        targets=((3.9, 2.0),),
        viewpoints=(Viewpoint(x_m=3.5, y_m=2.0),),
        depots=((0.5, 2.0),),
    )
    red = reduce_to_gtsp(problem, 1, DepotMode.SAME)
    via_corner = 2 * math.hypot(1.0, 1.0) + 1.0  # (0.5,2)->(1.5,1)->(2.5,1)->(3.5,2)
    depots = red.instance.depots
    assert depots is not None  # every watchman GTSP has depots
    assert depots.start[0, 0] == pytest.approx(via_corner)


def test_viewpoints_that_see_nothing_are_dropped() -> None:
    """Step 2 of the reduction removes viewpoints seeing no target from the GTSP."""
    env = _room()
    problem = InspectionProblem(
        environment=env,
        targets=((0.5, 3.9),),
        viewpoints=(Viewpoint(x_m=0.5, y_m=3.0), Viewpoint(x_m=3.5, y_m=2.0)),
        depots=((0.5, 0.5),),
        camera=Camera(range_m=1.5),
    )
    red = reduce_to_gtsp(problem, 1, DepotMode.SAME)
    assert red.viewpoint_of == (0,)


def test_unseen_target_is_a_clear_error() -> None:
    """A target no viewpoint sees is reported with its index and a fix."""
    with pytest.raises(WatchmanError, match=r"target 0 .* seen by no viewpoint"):
        InspectionProblem(
            environment=_room(),
            targets=((3.5, 2.0),),
            viewpoints=(Viewpoint(x_m=0.5, y_m=2.0),),
            depots=((0.5, 0.5),),
        )


def test_depot_inside_obstacle_is_rejected() -> None:
    """A depot inside a hole is rejected."""
    with pytest.raises(WatchmanError, match=r"depot 0 .* inside an obstacle"):
        InspectionProblem(
            environment=_room(),
            targets=((0.5, 3.5),),
            viewpoints=(Viewpoint(x_m=0.5, y_m=2.0),),
            depots=((2.0, 2.0),),
        )


def test_viewpoint_inside_obstacle_is_rejected() -> None:
    """A viewpoint inside a hole is rejected."""
    with pytest.raises(WatchmanError, match="viewpoint 0"):
        InspectionProblem(
            environment=_room(),
            targets=((0.5, 3.5),),
            viewpoints=(Viewpoint(x_m=2.0, y_m=2.0),),
            depots=((0.5, 0.5),),
        )


def test_too_few_depots_for_robots_is_rejected() -> None:
    """Interchangeable depots need one depot per robot."""
    problem = random_problem(np.random.default_rng(0), nx=3, ny=3, targets=2, depots=1)
    with pytest.raises(WatchmanError, match="one depot per robot"):
        reduce_to_gtsp(problem, 2, DepotMode.INTERCHANGEABLE)


def test_grid_viewpoints_lie_in_free_space() -> None:
    """Generated viewpoints are cell centres in free space only."""
    env = PolygonEnvironment(
        outer=SQUARE, holes=(((1.2, 1.2), (2.8, 1.2), (2.8, 2.8), (1.2, 2.8)),)
    )
    pts = grid_viewpoints(env, 1.0)
    assert len(pts) == 16 - 4  # the block covers four cell centres
    assert all(env.is_free(p) for p in pts)


def test_random_problem_is_reproducible() -> None:
    """The same seed gives the same targets and depots."""
    a = random_problem(np.random.default_rng(5), nx=5, ny=4, targets=6, depots=2)
    b = random_problem(np.random.default_rng(5), nx=5, ny=4, targets=6, depots=2)
    assert a.targets == b.targets and a.depots == b.depots
    assert len(a.viewpoints) == 20


@pytest.mark.parametrize("mode", list(DepotMode))
@pytest.mark.parametrize("m", [1, 2, 3])
def test_plan_sees_every_target_and_matches_brute_force(mode: DepotMode, m: int) -> None:
    """Planned tours see every target; the exact length equals brute force on the GTSP."""
    for seed in range(50):  # the first seed whose GTSP is small enough for the oracle
        problem = random_problem(
            np.random.default_rng(seed), nx=3, ny=3, targets=2, depots=3, range_m=1.1
        )
        red = reduce_to_gtsp(problem, m, mode)
        if red.instance.n <= 6:
            break
    assert red.instance.n <= 6
    plan = plan_inspection(problem, m, mode, MilpSolver(time_limit_s=20))
    assert set(plan.seen_targets) == set(range(len(problem.targets)))
    vis = problem.visibility()
    seen = {i for t in plan.tours for v in t for i in np.flatnonzero(vis[v])}
    assert seen == set(range(len(problem.targets)))
    assert plan.total_length == pytest.approx(brute_force_gtsp(red.instance).cost, abs=1e-6)


def test_plan_paths_have_the_reported_length() -> None:
    """The coordinate polylines add up to total_length and avoid obstacles."""
    problem = random_problem(np.random.default_rng(2), nx=5, ny=4, targets=5, depots=2)
    plan = plan_inspection(problem, 2, DepotMode.INTERCHANGEABLE, RoutingSolver(time_limit_s=0.2))
    length = sum(math.dist(a, b) for p in plan.paths for a, b in itertools.pairwise(p))
    assert length == pytest.approx(plan.total_length)
    env = problem.environment
    assert all(env.segment_free(a, b) for p in plan.paths for a, b in itertools.pairwise(p))


def test_make_solver_rejects_unknown_kind() -> None:
    """Only 'exact' and 'heuristic' solvers exist."""
    with pytest.raises(WatchmanError, match="exact"):
        make_solver("fast", 1.0)


@settings(max_examples=5, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(1, 3), mode=st.sampled_from(list(DepotMode)))
def test_heuristic_tours_see_every_target(seed: int, m: int, mode: DepotMode) -> None:
    """For random problems and any depot mode, the heuristic's tours see every target."""
    problem = random_problem(np.random.default_rng(seed), nx=4, ny=3, targets=5, depots=3)
    plan = plan_inspection(problem, m, mode, RoutingSolver(time_limit_s=0.05))
    vis = problem.visibility()
    seen = {i for t in plan.tours for v in t for i in np.flatnonzero(vis[v])}
    assert seen == set(range(len(problem.targets)))


def test_time_limited_exact_run_reports_a_valid_gap() -> None:
    """When the time limit stops the MILP, the gap is in (0, 1) and the bound <= length."""
    problem = load_problem(EXAMPLES / "room.yaml")
    plan = plan_inspection(problem, 2, DepotMode.INTERCHANGEABLE, make_solver("exact", 3.0))
    assert not plan.proven_optimal
    assert 0 < plan.gap < 1
    assert plan.lower_bound <= plan.total_length


def test_camera_rejects_bad_limits() -> None:
    """A non-positive range or a field of view outside (0, 360°] is rejected."""
    with pytest.raises(WatchmanError, match="range_m"):
        Camera(range_m=0.0)
    with pytest.raises(WatchmanError, match="fov_rad"):
        Camera(fov_rad=7.0)


def test_grid_shape_must_match_geometry() -> None:
    """A grid array whose shape disagrees with its geometry is rejected."""
    with pytest.raises(WatchmanError, match="shape"):
        GridEnvironment(
            cells=np.zeros((2, 3), dtype=np.int8),
            geometry=GridGeometry(width=2, height=3, resolution_m=1.0),
        )
