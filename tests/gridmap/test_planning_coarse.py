"""Tests for the coarse planner: inflation, the block graph, distance fields, refined paths.

The oracle is the exact fine-grid Dijkstra (:class:`gridmap.planning.GridPlanner`). Stated
tolerances, on building-like random maps (rectangular obstacles on open floor):

* a cost is within 10 % of the exact distance plus 2 planning cells, either way;
* a refined path is at most 15 % plus one planning cell longer than the exact shortest path.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from gridmap.coarse import CoarseGraph
from gridmap.coarse_cells import block_cells_for
from gridmap.coarse_planner import CoarsePathPlanner, CoarsePlanner, default_planning_cell_m
from gridmap.distance import DistanceFields
from gridmap.errors import PlanningError
from gridmap.planning import GridPathPlanner, GridPlanner, traversable
from gridmap.refine import corridor_path
from gridmap.traversability import Traversability, disc_rectangles, inflate
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry

RES = 0.1
COST_REL, COST_CELLS = 0.10, 2.0
PATH_REL, PATH_CELLS = 0.15, 1.0


def building(seed: int, height: int, width: int, rooms: int) -> npt.NDArray[np.bool_]:
    """Open floor with ``rooms`` rectangular obstacles and a sprinkle of single blocked cells."""
    rng = np.random.default_rng(seed)
    passable = np.ones((height, width), dtype=bool)
    for _ in range(rooms):
        y, x = rng.integers(0, height), rng.integers(0, width)
        h, w = rng.integers(1, 12, 2)
        passable[y : y + h, x : x + w] = False
    result: npt.NDArray[np.bool_] = passable & (rng.random((height, width)) < 0.97)
    return result


buildings = st.builds(
    building,
    st.integers(0, 2**32 - 1),
    st.integers(3, 48),
    st.integers(3, 48),
    st.integers(0, 10),
)
occupancy = st.tuples(st.integers(1, 30), st.integers(1, 30), st.integers(0, 2**32 - 1)).map(
    lambda t: np.random.default_rng(t[2]).choice(
        np.array([UNKNOWN, FREE, FREE, FREE, OCCUPIED], dtype=np.int8), (t[1], t[0])
    )
)


def path_length(path: list[tuple[int, int]]) -> float:
    """Length in metres of a chain of cells."""
    return sum(RES * math.dist(a, b) for a, b in itertools.pairwise(path))


def assert_valid(path: list[tuple[int, int]], passable: npt.NDArray[np.bool_]) -> None:
    """Every cell passable, every move one of the fine planner's (no corner cutting)."""
    for ix, iy in path:
        assert passable[iy, ix]
    for (ax, ay), (bx, by) in itertools.pairwise(path):
        assert max(abs(bx - ax), abs(by - ay)) == 1
        if ax != bx and ay != by:
            assert passable[ay, bx] and passable[by, ax]


@settings(max_examples=80, deadline=None)
@given(cells=occupancy, radius=st.sampled_from([0.0, 0.1, 0.15, 0.2, 0.25, 0.35]))
def test_inflate_equals_the_distance_transform(cells: npt.NDArray[np.int8], radius: float) -> None:
    """Dilating by the disc's rectangles gives traversable()'s cells exactly."""
    geometry = GridGeometry(width=cells.shape[1], height=cells.shape[0], resolution_m=RES)
    np.testing.assert_array_equal(inflate(cells, RES, radius), traversable(cells, geometry, radius))


def test_disc_rectangles_cover_the_disc() -> None:
    """A 0.2 m radius at 0.05 m is the 4-cell disc: widths 4, 3, 3, 2 and the tip."""
    assert disc_rectangles(0.2, 0.05) == [(0, 4), (2, 3), (3, 2), (4, 0)]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), size=st.tuples(st.integers(2, 70), st.integers(2, 70)))
def test_traversability_updates_equal_a_full_recompute(seed: int, size: tuple[int, int]) -> None:
    """After revealing patches one by one, the kept grid equals traversable() of the map."""
    height, width = size
    rng = np.random.default_rng(seed)
    truth = rng.choice(np.array([FREE] * 6 + [OCCUPIED], dtype=np.int8), (height, width))
    geometry = GridGeometry(width=width, height=height, resolution_m=0.05)
    kept = Traversability(geometry, 0.2)
    cells = np.full((height, width), UNKNOWN, dtype=np.int8)
    for _ in range(4):
        y, x = rng.integers(0, height), rng.integers(0, width)
        cells[y : y + 20, x : x + 20] = truth[y : y + 20, x : x + 20]
        kept.update(cells)
        np.testing.assert_array_equal(kept.passable, traversable(cells, geometry, 0.2))


def _edges(graph: CoarseGraph) -> list[tuple[int, int, int, int, float]]:
    """Every edge as (block, part) -> (block, part) with its weight, whatever the ids."""
    coo = graph.graph.tocoo()
    block, part = graph.node_block, graph.node_part
    return sorted(
        (int(block[r]), int(part[r]), int(block[c]), int(part[c]), round(float(w), 9))
        for r, c, w in zip(coo.row, coo.col, coo.data, strict=True)
    )


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    size=st.tuples(st.integers(2, 50), st.integers(2, 50)),
    k=st.integers(1, 5),
)
def test_block_graph_updates_equal_a_full_build(seed: int, size: tuple[int, int], k: int) -> None:
    """Updating windows one by one gives the graph a build from scratch gives."""
    height, width = size
    rng = np.random.default_rng(seed)
    passable = np.zeros((height, width), dtype=bool)
    kept = CoarseGraph(height, width, k, RES)
    for _ in range(5):
        y0, x0 = int(rng.integers(0, height)), int(rng.integers(0, width))
        y1 = min(height, y0 + int(rng.integers(1, 20)))
        x1 = min(width, x0 + int(rng.integers(1, 20)))
        passable[y0:y1, x0:x1] = rng.random((y1 - y0, x1 - x0)) < 0.8
        kept.update(passable, [(slice(y0, y1), slice(x0, x1))])
    full = CoarseGraph(height, width, k, RES)
    full.update(passable)
    assert _edges(kept) == _edges(full)


@settings(max_examples=80, deadline=None)
@given(passable=buildings, k=st.integers(1, 5), pick=st.integers(0, 10**6))
def test_costs_match_the_exact_planner_within_tolerance(
    passable: npt.NDArray[np.bool_], k: int, pick: int
) -> None:
    """Reachability is exact; costs are within 10 % + 2 cells of fine-grid Dijkstra."""
    cells = np.argwhere(passable)
    if len(cells) == 0:
        return
    iy, ix = (int(v) for v in cells[pick % len(cells)])
    graph = CoarseGraph(passable.shape[0], passable.shape[1], k, RES)
    graph.update(passable)
    costs = DistanceFields(graph, [(ix, iy)]).costs([(int(x), int(y)) for y, x in cells])[0]
    exact = GridPlanner(passable, RES).distances_from((ix, iy))[cells[:, 0], cells[:, 1]]
    np.testing.assert_array_equal(np.isfinite(costs), np.isfinite(exact))
    finite = np.isfinite(exact)
    slack = COST_REL * exact[finite] + COST_CELLS * k * RES
    assert np.all(np.abs(costs[finite] - exact[finite]) <= slack)


@settings(max_examples=60, deadline=None)
@given(passable=buildings, k=st.integers(1, 5), pick=st.integers(0, 10**6))
def test_refined_paths_are_valid_and_short(
    passable: npt.NDArray[np.bool_], k: int, pick: int
) -> None:
    """A refined path only uses passable fine cells and legal moves, and is within tolerance."""
    cells = np.argwhere(passable)
    if len(cells) == 0:
        return
    iy, ix = (int(v) for v in cells[pick % len(cells)])
    graph = CoarseGraph(passable.shape[0], passable.shape[1], k, RES)
    graph.update(passable)
    fields = DistanceFields(graph, [(ix, iy)])
    exact = GridPlanner(passable, RES).distances_from((ix, iy))
    for gy, gx in cells[:: max(1, len(cells) // 12)]:
        goal = (int(gx), int(gy))
        nodes = fields.node_path(0, goal)
        if not math.isfinite(exact[gy, gx]):
            assert nodes is None
            continue
        assert nodes is not None
        path = corridor_path(passable, graph, nodes, (ix, iy), goal)
        assert path is not None
        assert path[0] == (ix, iy)
        assert path[-1] == goal
        assert_valid(path, passable)
        assert path_length(path) <= (1 + PATH_REL) * exact[gy, gx] + PATH_CELLS * k * RES + 1e-9


@settings(max_examples=40, deadline=None)
@given(cells=occupancy, pick=st.integers(0, 10**6))
def test_planner_paths_never_touch_an_occupied_cell(cells: npt.NDArray[np.int8], pick: int) -> None:
    """On any map, a coarse path keeps the robot radius from every occupied fine cell."""
    geometry = GridGeometry(width=cells.shape[1], height=cells.shape[0], resolution_m=0.05)
    planner = CoarsePlanner(geometry, 0.1, planning_cell_m=0.15)
    planner.update(cells)
    passable = traversable(cells, geometry, 0.1)
    clearance = ndimage.distance_transform_edt(cells != OCCUPIED, sampling=0.05)
    free = np.argwhere(passable)
    if len(free) == 0:
        return
    start = (int(free[pick % len(free), 1]), int(free[pick % len(free), 0]))
    fields = planner.distances([start])
    for gy, gx in free[:: max(1, len(free) // 8)]:
        path = planner.path(fields, 0, (int(gx), int(gy)))
        if path is None:
            continue
        assert_valid(path, passable)
        for px, py in path:
            assert cells[py, px] == FREE
            assert clearance[py, px] > 0.1 or not (cells == OCCUPIED).any()


def test_a_door_one_cell_wide_stays_open() -> None:
    """A one-cell gap in a wall joins both sides, whatever the block size."""
    passable = np.ones((12, 12), dtype=bool)
    passable[:, 6] = False
    passable[5, 6] = True
    for k in (1, 2, 3, 4):
        graph = CoarseGraph(12, 12, k, RES)
        graph.update(passable)
        fields = DistanceFields(graph, [(0, 0)])
        assert math.isfinite(fields.costs([(11, 11)])[0, 0])
        nodes = fields.node_path(0, (11, 11))
        assert nodes is not None
        path = corridor_path(passable, graph, nodes, (0, 0), (11, 11))
        assert path is not None
        assert (6, 5) in path


def test_blocks_split_by_a_wall_are_two_nodes() -> None:
    """A wall through a block makes two parts that are not joined to each other."""
    passable = np.ones((4, 4), dtype=bool)
    passable[:, 1] = False
    graph = CoarseGraph(4, 4, 4, RES)
    graph.update(passable)
    assert graph.parts_max == 2
    left, right = graph.node_of(np.array([0, 3]), np.array([0, 0]))
    assert left != right
    assert math.isinf(DistanceFields(graph, [(0, 0)]).costs([(3, 0)])[0, 0])


def test_open_floor_costs_are_exact() -> None:
    """Without obstacles the block graph measures the fine grid's octile distances."""
    passable = np.ones((40, 40), dtype=bool)
    graph = CoarseGraph(40, 40, 4, RES)
    graph.update(passable)
    goals = [(39, 39), (39, 0), (21, 33), (1, 2)]
    costs = DistanceFields(graph, [(1, 2)]).costs(goals)[0]
    exact = GridPlanner(passable, RES).distances_from((1, 2))
    expected = [exact[y, x] for x, y in goals]
    np.testing.assert_allclose(costs, expected, atol=COST_CELLS * 4 * RES)
    assert costs[-1] == 0.0


def test_a_missing_start_gives_infinite_costs() -> None:
    """A None start (robot off every passable cell) costs inf to everything."""
    graph = CoarseGraph(5, 5, 2, RES)
    graph.update(np.ones((5, 5), dtype=bool))
    fields = DistanceFields(graph, [None, (0, 0)])
    costs = fields.costs([(4, 4)])
    assert math.isinf(costs[0, 0])
    assert math.isfinite(costs[1, 0])
    assert fields.node_path(0, (4, 4)) is None


def test_off_grid_cells_are_rejected() -> None:
    """Starts and goals off the grid raise PlanningError."""
    graph = CoarseGraph(5, 5, 2, RES)
    graph.update(np.ones((5, 5), dtype=bool))
    with pytest.raises(PlanningError, match="off the"):
        DistanceFields(graph, [(5, 0)])
    with pytest.raises(PlanningError, match="off the"):
        DistanceFields(graph, [(0, 0)]).costs([(0, 9)])


@pytest.mark.parametrize(
    ("cell_m", "res", "expected"), [(0.2, 0.05, 4), (0.2, 0.1, 2), (0.05, 0.1, 1), (0.3, 0.1, 3)]
)
def test_block_cells_round_down_to_whole_cells(cell_m: float, res: float, expected: int) -> None:
    """The block side is the most whole fine cells that fit, at least one."""
    assert block_cells_for(cell_m, res) == expected


def test_bad_block_sizes_are_rejected() -> None:
    """A block size that is not > 0 raises PlanningError."""
    with pytest.raises(PlanningError, match="planning_cell_m"):
        block_cells_for(0.0, 0.1)
    with pytest.raises(PlanningError, match="block_cells"):
        CoarseGraph(4, 4, 0, RES)


def test_the_default_cell_is_the_robot_radius() -> None:
    """With no cell size given, blocks are the robot radius in whole fine cells."""
    assert default_planning_cell_m(0.2, 0.05) == pytest.approx(0.2)
    assert default_planning_cell_m(0.2, 0.1) == pytest.approx(0.2)
    assert default_planning_cell_m(0.0, 0.1) == pytest.approx(0.1)
    geometry = GridGeometry(width=10, height=10, resolution_m=0.05)
    assert CoarsePlanner(geometry, 0.2).planning_cell_m == pytest.approx(0.2)


def test_nearest_passable_finds_the_closest_cell() -> None:
    """A blocked cell snaps to the closest passable one; too far gives None."""
    cells = np.full((30, 30), OCCUPIED, dtype=np.int8)
    cells[20, 25] = FREE
    geometry = GridGeometry(width=30, height=30, resolution_m=RES)
    planner = CoarsePlanner(geometry, 0.0)
    planner.update(cells)
    assert planner.nearest_passable((25, 20)) == (25, 20)
    assert planner.nearest_passable((0, 0)) == (25, 20)
    assert planner.nearest_passable((0, 0), max_distance_m=1.0) is None


def test_path_planner_agrees_with_the_exact_one_on_a_corridor() -> None:
    """CoarsePathPlanner drives an L-shaped corridor about as far as GridPathPlanner."""
    cells = np.full((40, 40), OCCUPIED, dtype=np.int8)
    cells[2:8, 2:38] = FREE
    cells[2:38, 30:38] = FREE
    geometry = GridGeometry(width=40, height=40, resolution_m=RES)
    start, goal = (0.5, 0.5), (3.4, 3.5)
    coarse = CoarsePathPlanner(0.1, planning_cell_m=0.3).plan(cells, geometry, start, goal)
    exact = GridPathPlanner(0.1).plan(cells, geometry, start, goal)
    assert coarse is not None and exact is not None
    assert coarse[0] == start and coarse[-1] == exact[-1]

    def length(points: list[tuple[float, float]]) -> float:
        return sum(math.dist(a, b) for a, b in itertools.pairwise(points))

    assert length(coarse) <= (1 + PATH_REL) * length(exact) + PATH_CELLS * 0.3
    assert CoarsePathPlanner(0.1).plan(cells, geometry, start, (0.05, 3.95)) is None


@settings(max_examples=40, deadline=None)
@given(passable=buildings, k=st.integers(1, 5), pick=st.integers(0, 10**6))
def test_refined_costs_are_fine_path_lengths(
    passable: npt.NDArray[np.bool_], k: int, pick: int
) -> None:
    """Corridor-refined costs are never below the exact distance and within tolerance."""
    cells = np.argwhere(passable)
    if len(cells) == 0:
        return
    iy, ix = (int(v) for v in cells[pick % len(cells)])
    height, width = passable.shape
    occupancy = np.where(passable, FREE, OCCUPIED).astype(np.int8)
    planner = CoarsePlanner(
        GridGeometry(width=width, height=height, resolution_m=RES), 0.0, planning_cell_m=k * RES
    )
    planner.update(occupancy)
    goals = [(int(x), int(y)) for y, x in cells[:: max(1, len(cells) // 10)]]
    fields = planner.distances([(ix, iy)])
    refined = planner.refined_costs(fields, 0, goals)
    exact = GridPlanner(passable, RES).distances_from((ix, iy))
    for goal, cost in zip(goals, refined, strict=True):
        truth = exact[goal[1], goal[0]]
        assert math.isfinite(cost) == math.isfinite(truth)
        if math.isfinite(truth):
            assert truth - 1e-9 <= cost <= (1 + PATH_REL) * truth + PATH_CELLS * k * RES + 1e-9
