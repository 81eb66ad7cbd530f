"""Tests for gridmap.planning: traversability and the Dijkstra grid planner."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gridmap.errors import GridMapError, PlanningError
from gridmap.planning import GridPathPlanner, GridPlanner, traversable
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry

RES = 0.1


def grid_from(rows: list[str]) -> npt.NDArray[np.bool_]:
    """Passable grid from strings ('.' passable, '#' blocked), first string is row 0."""
    return np.array([[c == "." for c in row] for row in rows], dtype=bool)


def oracle_graph(passable: npt.NDArray[np.bool_], res: float) -> nx.Graph[tuple[int, int]]:
    """The 8-connected, no-corner-cutting graph built one cell at a time."""
    height, width = passable.shape
    graph: nx.Graph[tuple[int, int]] = nx.Graph()
    for iy in range(height):
        for ix in range(width):
            if not passable[iy, ix]:
                continue
            graph.add_node((ix, iy))
            for dx, dy in ((1, 0), (0, 1), (1, 1), (-1, 1)):
                jx, jy = ix + dx, iy + dy
                if not (0 <= jx < width and 0 <= jy < height) or not passable[jy, jx]:
                    continue
                if dx and dy and not (passable[iy, jx] and passable[jy, ix]):
                    continue
                graph.add_edge((ix, iy), (jx, jy), weight=res * math.hypot(dx, dy))
    return graph


random_grids = st.tuples(st.integers(1, 9), st.integers(1, 9), st.integers(0, 2**32 - 1)).map(
    lambda t: np.random.default_rng(t[2]).random((t[1], t[0])) < 0.7
)


@settings(max_examples=60, deadline=None)
@given(passable=random_grids, pick=st.integers(0, 10**6))
def test_distances_match_networkx(passable: npt.NDArray[np.bool_], pick: int) -> None:
    """Dijkstra distances equal networkx shortest paths on the same grid graph."""
    cells = np.argwhere(passable)
    if len(cells) == 0:
        return
    iy, ix = (int(v) for v in cells[pick % len(cells)])
    got = GridPlanner(passable, RES).distances_from((ix, iy))
    lengths = nx.single_source_dijkstra_path_length(oracle_graph(passable, RES), (ix, iy))
    expected = np.full(passable.shape, np.inf)
    for (jx, jy), length in lengths.items():
        expected[jy, jx] = length
    np.testing.assert_allclose(got, expected)


@settings(max_examples=60, deadline=None)
@given(passable=random_grids, pick=st.integers(0, 10**6))
def test_paths_are_valid_and_as_long_as_the_distance(
    passable: npt.NDArray[np.bool_], pick: int
) -> None:
    """Paths use passable cells and legal moves, and are as long as the distance."""
    cells = np.argwhere(passable)
    if len(cells) == 0:
        return
    iy, ix = (int(v) for v in cells[pick % len(cells)])
    planner = GridPlanner(passable, RES)
    distances = planner.distances_from((ix, iy))
    for gy, gx in cells:
        path = planner.path_to((int(gx), int(gy)))
        if not math.isfinite(distances[gy, gx]):
            assert path is None
            continue
        assert path is not None
        assert path[0] == (ix, iy)
        assert path[-1] == (gx, gy)
        length = 0.0
        for (ax, ay), (bx, by) in itertools.pairwise(path):
            assert passable[by, bx]
            assert max(abs(bx - ax), abs(by - ay)) == 1
            if ax != bx and ay != by:
                assert passable[ay, bx] and passable[by, ax]
            length += RES * math.hypot(bx - ax, by - ay)
        assert length == pytest.approx(distances[gy, gx])


def test_diagonal_costs_sqrt_two_cells() -> None:
    """In open space a diagonal neighbour is sqrt(2) cells away."""
    distances = GridPlanner(grid_from(["...", "...", "..."]), RES).distances_from((0, 0))
    assert distances[1, 1] == pytest.approx(RES * math.sqrt(2))
    assert distances[2, 2] == pytest.approx(2 * RES * math.sqrt(2))


def test_no_corner_cutting_past_one_blocked_cell() -> None:
    """With one orthogonal cell blocked the diagonal is refused: the way round is 2 cells."""
    distances = GridPlanner(grid_from([".#", ".."]), RES).distances_from((0, 0))
    assert distances[1, 1] == pytest.approx(2 * RES)


def test_no_squeezing_between_diagonal_walls() -> None:
    """Two diagonally touching walls seal the gap between them."""
    planner = GridPlanner(grid_from([".#", "#."]), RES)
    assert math.isinf(planner.distances_from((0, 0))[1, 1])
    assert planner.path_to((1, 1)) is None


def test_unreachable_cells_are_infinite_and_have_no_path() -> None:
    """A wall splitting the grid makes the far side inf and pathless."""
    planner = GridPlanner(grid_from(["..#..", "..#..", "..#.."]), RES)
    distances = planner.distances_from((0, 0))
    assert np.isinf(distances[:, 3:]).all()
    assert np.isfinite(distances[:, :2]).all()
    assert planner.path_to((4, 2)) is None


def test_blocked_goal_has_no_path() -> None:
    """A goal on a blocked cell gives None."""
    planner = GridPlanner(grid_from(["..#"]), RES)
    assert planner.path((0, 0), (2, 0)) is None


def test_path_to_same_cell_is_that_cell() -> None:
    """The path from a cell to itself is that one cell."""
    assert GridPlanner(grid_from(["..."]), RES).path((1, 0), (1, 0)) == [(1, 0)]


def test_path_to_needs_a_source() -> None:
    """path_to before distances_from raises PlanningError."""
    with pytest.raises(PlanningError, match="call distances_from"):
        GridPlanner(grid_from(["..."]), RES).path_to((1, 0))


def test_blocked_start_is_rejected() -> None:
    """distances_from a blocked cell raises PlanningError suggesting nearest_passable."""
    with pytest.raises(PlanningError, match="nearest_passable"):
        GridPlanner(grid_from([".#"]), RES).distances_from((1, 0))


def test_off_grid_cells_are_rejected() -> None:
    """Cells outside the grid raise PlanningError."""
    planner = GridPlanner(grid_from(["..."]), RES)
    with pytest.raises(PlanningError, match="off the 3 x 1 grid"):
        planner.distances_from((3, 0))
    planner.distances_from((0, 0))
    with pytest.raises(PlanningError, match="off the"):
        planner.path_to((0, -1))


def test_planner_input_is_validated() -> None:
    """Non-boolean grids and bad resolutions raise PlanningError."""
    with pytest.raises(PlanningError, match="2-D bool"):
        GridPlanner(np.zeros((2, 2), dtype=np.int8), RES)
    with pytest.raises(PlanningError, match="resolution_m"):
        GridPlanner(grid_from([".."]), 0.0)


def test_planning_error_is_a_coordinator_error() -> None:
    """PlanningError derives from GridMapError."""
    assert issubclass(PlanningError, GridMapError)


def test_nearest_passable_returns_a_passable_cell_unchanged() -> None:
    """A passable cell snaps to itself."""
    assert GridPlanner(grid_from(["..."]), RES).nearest_passable((1, 0)) == (1, 0)


def test_nearest_passable_snaps_to_the_closest_cell() -> None:
    """A blocked cell snaps to the Euclidean-nearest passable cell."""
    planner = GridPlanner(grid_from(["####.", "#####", "....."]), RES)
    assert planner.nearest_passable((4, 1)) in {(4, 0), (4, 2)}
    assert planner.nearest_passable((0, 0)) == (0, 2)


def test_nearest_passable_respects_the_distance_cap() -> None:
    """Nothing within max_distance_m gives None; no passable cell at all gives None."""
    planner = GridPlanner(grid_from(["###."]), RES)
    assert planner.nearest_passable((0, 0), max_distance_m=0.25) is None
    assert planner.nearest_passable((0, 0), max_distance_m=0.35) == (3, 0)
    assert GridPlanner(grid_from(["##"]), RES).nearest_passable((0, 0)) is None


def cells_grid(rows: list[str]) -> tuple[npt.NDArray[np.int8], GridGeometry]:
    """Cells from strings ('.' free, '#' occupied, '?' unknown), first string is row 0."""
    values = {".": FREE, "#": OCCUPIED, "?": UNKNOWN}
    cells = np.array([[values[c] for c in row] for row in rows], dtype=np.int8)
    geometry = GridGeometry(width=cells.shape[1], height=cells.shape[0], resolution_m=RES)
    return cells, geometry


def test_traversable_inflates_walls_by_the_radius() -> None:
    """Cells within the radius of a wall (centre to centre) are not traversable."""
    cells, geometry = cells_grid([".....", ".....", "..#..", ".....", "....."])
    result = traversable(cells, geometry, 0.15)
    assert not result[1:4, 1:4].any()
    assert result[0, :].all() and result[:, 0].all()


def test_traversable_radius_zero_is_free_space() -> None:
    """With radius 0 exactly the free cells are traversable."""
    cells, geometry = cells_grid([".#?", "..#"])
    np.testing.assert_array_equal(traversable(cells, geometry, 0.0), cells == FREE)


def test_unknown_is_not_traversable_and_does_not_inflate() -> None:
    """Unknown cells are excluded but leave their free neighbours traversable."""
    cells, geometry = cells_grid(["..?..", "....."])
    result = traversable(cells, geometry, 0.5)
    assert result.tolist() == [[True, True, False, True, True], [True] * 5]


@settings(max_examples=40, deadline=None)
@given(
    grid=st.tuples(st.integers(1, 8), st.integers(1, 8), st.integers(0, 2**32 - 1)),
    radius=st.floats(0.0, 0.5),
)
def test_traversable_matches_brute_force(grid: tuple[int, int, int], radius: float) -> None:
    """traversable equals a direct check of every free cell against every occupied cell."""
    width, height, seed = grid
    cells = np.random.default_rng(seed).choice(
        np.array([FREE, FREE, OCCUPIED, UNKNOWN], dtype=np.int8), (height, width)
    )
    geometry = GridGeometry(width=width, height=height, resolution_m=RES)
    walls = np.argwhere(cells == OCCUPIED)
    expected = np.zeros((height, width), dtype=bool)
    for iy, ix in np.argwhere(cells == FREE):
        expected[iy, ix] = all(RES * math.hypot(ix - wx, iy - wy) > radius for wy, wx in walls)
    np.testing.assert_array_equal(traversable(cells, geometry, radius), expected)


def test_traversable_input_is_validated() -> None:
    """A shape mismatch or a negative radius raises PlanningError."""
    cells, geometry = cells_grid(["..."])
    with pytest.raises(PlanningError, match="does not match geometry"):
        traversable(cells.T, geometry, 0.1)
    with pytest.raises(PlanningError, match="radius_m"):
        traversable(cells, geometry, -0.1)


def test_agent_planner_finds_far_wire_goal_unreachable() -> None:
    """A finite goal 1e308 m away (valid on the wire) is unreachable, not an OverflowError."""
    geometry = GridGeometry(width=5, height=5, resolution_m=0.1)
    cells = np.full((5, 5), FREE, dtype=np.int8)
    planner = GridPathPlanner(0.0)
    assert planner.plan(cells, geometry, (0.25, 0.25), (1e308, -1e308)) is None
    assert planner.plan(cells, geometry, (0.25, 0.25), (0.45, 0.45)) is not None
