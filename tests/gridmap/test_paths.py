"""Cell paths as polylines, and the agent's check that its map does not block a planned path."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gridmap.errors import PlanningError
from gridmap.paths import cell_path_polyline, path_blocked
from gridmap.planning import GridPlanner, traversable
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry

GEO = GridGeometry(width=10, height=8, resolution_m=0.5, origin_x_m=-1.0, origin_y_m=2.0)


def _centre(ix: int, iy: int) -> tuple[float, float]:
    return GEO.cell_to_world(ix, iy)


def test_a_straight_run_keeps_its_ends_and_turns_only() -> None:
    """An L of cells becomes three vertices: the start, the corner and the end."""
    cells = [(1, 1), (2, 1), (3, 1), (4, 1), (4, 2), (4, 3)]
    poly = cell_path_polyline(cells, GEO)
    assert poly.dtype == np.float32 and poly.shape == (3, 2)
    expected = [_centre(1, 1), _centre(4, 1), _centre(4, 3)]
    np.testing.assert_allclose(poly, np.array(expected), atol=1e-6)


def test_repeats_and_single_cells() -> None:
    """A repeated cell is one cell; one cell is one point; no cells is no points."""
    assert cell_path_polyline([(2, 2), (2, 2)], GEO).shape == (1, 2)
    assert cell_path_polyline([], GEO).shape == (0, 2)


def test_a_jump_between_cells_is_refused() -> None:
    """Cells that are not 8-neighbours are not a planner's path."""
    with pytest.raises(PlanningError, match="8-neighbouring"):
        cell_path_polyline([(0, 0), (2, 0)], GEO)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from([(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, 1)]), max_size=30))
def test_the_polyline_passes_through_every_cell_centre(steps: list[tuple[int, int]]) -> None:
    """Every cell of a random 8-connected walk lies on the polyline, in order, and the
    polyline is exactly as long as the walk."""
    cells = [(0, 0)]
    for dx, dy in steps:
        cells.append((cells[-1][0] + dx, cells[-1][1] + dy))
    distinct = [c for i, c in enumerate(cells) if i == 0 or c != cells[i - 1]]
    poly = cell_path_polyline(cells, GEO).astype(np.float64)
    walk = sum(math.dist(_centre(*a), _centre(*b)) for a, b in itertools.pairwise(distinct))
    length = float(np.hypot(*np.diff(poly, axis=0).T).sum()) if len(poly) > 1 else 0.0
    assert length == pytest.approx(walk, abs=1e-4)
    vertex = 0
    for cell in distinct:  # each centre lies on the segment at or after the last one found
        p = np.array(_centre(*cell))
        while vertex < len(poly) - 1:
            a, b = poly[vertex], poly[vertex + 1]
            t = float(np.dot(p - a, b - a) / max(np.dot(b - a, b - a), 1e-12))
            if -1e-6 <= t <= 1 + 1e-6 and np.linalg.norm(a + t * (b - a) - p) < 1e-4:
                break
            vertex += 1
        else:
            assert np.linalg.norm(poly[-1] - p) < 1e-4


def _room() -> np.ndarray:
    cells = np.full((GEO.height, GEO.width), FREE, dtype=np.int8)
    cells[[0, -1], :] = OCCUPIED
    cells[:, [0, -1]] = OCCUPIED
    return cells


def test_a_clear_path_is_not_blocked_and_a_wall_across_it_is() -> None:
    """Driving across the room is clear; a wall cell put on the path blocks it."""
    cells = _room()
    path = [_centre(1, 3), _centre(2, 3), _centre(8, 3)]
    assert not path_blocked(cells, GEO, path, 0.0)
    cells[3, 5] = OCCUPIED
    assert path_blocked(cells, GEO, path, 0.0)


def test_the_radius_counts_from_the_second_point_on() -> None:
    """A robot standing next to a wall may leave it; the planned path must keep the radius."""
    cells = _room()
    along_wall = [_centre(1, 1), _centre(2, 3), _centre(7, 3)]
    assert not path_blocked(cells, GEO, along_wall, 0.5)  # standing at the wall: fine
    hugging = [_centre(2, 3), _centre(2, 1), _centre(7, 1)]
    assert path_blocked(cells, GEO, hugging, 0.5)  # planned along the wall: too close


def test_unknown_cells_do_not_block_and_leaving_the_grid_does() -> None:
    """An agent that knows less than the planner (unknown cells) drives; off the grid: not."""
    cells = _room()
    cells[2:5, 3:7] = UNKNOWN
    assert not path_blocked(cells, GEO, [_centre(1, 3), _centre(8, 3)], 0.0)
    assert path_blocked(cells, GEO, [_centre(1, 3), (100.0, 3.0)], 0.0)


def test_bad_arguments_are_refused() -> None:
    """Shape, radius and coordinates are checked with specific errors."""
    cells = _room()
    with pytest.raises(PlanningError, match="shape"):
        path_blocked(cells[:-1], GEO, [_centre(1, 1), _centre(2, 2)], 0.0)
    with pytest.raises(PlanningError, match="radius"):
        path_blocked(cells, GEO, [_centre(1, 1), _centre(2, 2)], math.nan)
    with pytest.raises(PlanningError, match="finite"):
        path_blocked(cells, GEO, [(math.nan, 0.0), _centre(2, 2)], 0.0)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([0.0, 0.5, 0.8]))
def test_a_planners_path_is_never_blocked_on_its_own_map(seed: int, radius: float) -> None:
    """The exact planner's path (as a polyline from its start cell) is clear on the map it
    was planned on, for the radius it was planned with: the agent's check never refuses it."""
    rng = np.random.default_rng(seed)
    cells = _room()
    cells[rng.random(cells.shape) < 0.15] = OCCUPIED
    cells[rng.random(cells.shape) < 0.1] = UNKNOWN
    passable = traversable(cells, GEO, radius)
    free = np.argwhere(passable)
    if len(free) < 2:
        return
    (sy, sx), (gy, gx) = free[rng.choice(len(free), 2, replace=False)]
    planner = GridPlanner(passable, GEO.resolution_m)
    planner.distances_from((int(sx), int(sy)))
    cell_path = planner.path_to((int(gx), int(gy)))
    if cell_path is None or len(cell_path) < 2:
        return
    poly = cell_path_polyline(cell_path, GEO)
    assert not path_blocked(cells, GEO, [tuple(poly[0]), *map(tuple, poly)], radius)
