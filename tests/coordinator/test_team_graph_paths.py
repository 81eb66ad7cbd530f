"""Eq. 10's path lengths asked only for the pairs that need them (Dewan et al. 2013 §IV), and
the team-mode graph against the all-pairs one (whole-graph distance fields, sight per pair)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from coordinator.allocation import make_allocator
from coordinator.exploration import ExplorationConfig
from coordinator.iteration_plan import RobotState
from coordinator.team_graph import UgvGraph, pair_distances, planner_path_lengths
from coordinator.team_mode import TeamModePlanner
from coordinator.teams import TeamFormationConfig, form_teams
from coordinator.visibility import line_of_sight
from gridmap.coarse_planner import CoarsePlanner
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry

GEO = GridGeometry(width=100, height=100, resolution_m=0.1)
# Two UGVs south of a wall at y = 5 m (door at x in [8.5, 9.9] m), two north of it.
XY = np.array([[2.0, 4.0], [3.0, 4.0], [2.0, 6.0], [8.0, 6.0]])


def _walled() -> npt.NDArray[np.int8]:
    cells = np.full((100, 100), FREE, dtype=np.int8)
    cells[[0, -1], :] = OCCUPIED
    cells[:, [0, -1]] = OCCUPIED
    cells[50, :85] = OCCUPIED
    return cells


class _NoMaps:
    def joined(self, members: object) -> tuple[npt.NDArray[np.int8], npt.NDArray[np.int8]]:
        empty = np.full((GEO.height, GEO.width), UNKNOWN, dtype=np.int8)
        return empty, empty.copy()


def _planner() -> CoarsePlanner:
    planner = CoarsePlanner(GEO, 0.1)
    planner.update(_walled())
    return planner


def test_needed_pairs_get_the_lengths_of_the_full_matrix() -> None:
    """A needed pair's length is bit for bit the one all-pairs Dijkstra gives."""
    needed = np.zeros((4, 4), dtype=bool)
    needed[0, 2] = needed[2, 0] = True
    full = planner_path_lengths(_planner(), XY)
    some = planner_path_lengths(_planner(), XY, needed=needed)
    assert some[0, 2] == full[0, 2] and some[2, 0] == full[2, 0]
    assert np.isfinite(full[0, 2])


def test_pairs_not_needed_are_not_computed() -> None:
    """Pairs outside ``needed`` are NaN, and a UGV in no needed pair is no Dijkstra source."""
    needed = np.zeros((4, 4), dtype=bool)
    needed[0, 2] = needed[2, 0] = True
    some = planner_path_lengths(_planner(), XY, needed=needed)
    off = ~np.eye(4, dtype=bool)
    assert bool(np.isnan(some[1][off[1]]).all()) and bool(np.isnan(some[:, 3][off[:, 3]]).all())
    assert bool((np.diagonal(some) == 0.0).all())


def _all_pairs_graph(
    cells: npt.NDArray[np.int8], geo: GridGeometry, xy: npt.NDArray[np.float64], radius_m: float
) -> UgvGraph:
    """Eq. 9-10 the long way: sight traced per pair, every length from one Dijkstra call on
    the whole block graph (:class:`gridmap.distance.DistanceFields`)."""
    blocked = cells == OCCUPIED
    ends = [geo.world_to_cell(float(x), float(y)) for x, y in xy]
    reach = float(np.hypot(geo.width, geo.height))
    seen = np.eye(len(xy), dtype=bool)
    for i in range(len(xy)):
        for j in range(i + 1, len(xy)):
            seen[i, j] = seen[j, i] = line_of_sight(
                blocked, [ends[i]], [ends[j]], range_cells=reach
            )[0, 0]
    planner = CoarsePlanner(geo, radius_m)
    planner.update(cells)
    starts = [planner.start_cell(float(x), float(y)) for x, y in xy]
    lengths = np.full((len(xy), len(xy)), np.inf)
    have = [i for i, s in enumerate(starts) if s is not None]
    cells_have = [s for s in starts if s is not None]
    lengths[np.ix_(have, have)] = planner.distances(cells_have).costs(cells_have)
    ids = [f"ugv{i + 1}" for i in range(len(xy))]
    return UgvGraph.from_positions(ids, xy, visible=seen, path_lengths_m=lengths)


def _ugvs(xy: npt.NDArray[np.float64]) -> list[RobotState]:
    return [
        RobotState(agent_id=f"ugv{i + 1}", kind="ugv", x_m=float(x), y_m=float(y))
        for i, (x, y) in enumerate(xy)
    ]


def _team_mode(geo: GridGeometry, path_cell_m: float | None = None) -> TeamModePlanner:
    """Team mode with Eq. 10's lengths on ``path_cell_m`` blocks (None: the planner's, exact)."""
    formation = TeamFormationConfig(mode="auto", path_cell_m=path_cell_m)
    return TeamModePlanner(
        geo, ExplorationConfig(robot_radius_m=0.1), None, formation, _NoMaps()
    )  # fmt: skip


def test_team_mode_graph_equals_the_all_pairs_graph() -> None:
    """The team-mode graph (occluded pairs only) has the distances of the all-pairs one."""
    cells = _walled()
    graph = _team_mode(GEO).graph(cells, _ugvs(XY))
    full = _all_pairs_graph(cells, GEO, XY, 0.1)
    assert bool((full.distances_m > pair_distances(XY) + 1e-9).any())  # a wall in between
    np.testing.assert_array_equal(graph.distances_m, full.distances_m)


def _offices(rng: np.random.Generator, geo: GridGeometry) -> npt.NDArray[np.int8]:
    """Known rooms with doors around a few UGV groups, unknown space between some of them."""
    cells = np.full((geo.height, geo.width), UNKNOWN, dtype=np.int8)
    for _ in range(6):
        x, y = int(rng.integers(0, geo.width - 50)), int(rng.integers(0, geo.height - 40))
        cells[y : y + 40, x : x + 50] = FREE
    for ix in range(40, geo.width, 40):
        column = cells[:, ix]
        column[column == FREE] = OCCUPIED
        door = int(rng.integers(0, geo.height - 6))
        cells[door : door + 6, ix] = FREE
    for iy in range(40, geo.height, 40):
        row = cells[iy, :]
        row[row == FREE] = OCCUPIED
        for x0 in range(0, geo.width, 40):
            door = x0 + int(rng.integers(1, 30))
            cells[iy, door : door + 6] = FREE
    return cells


@pytest.mark.parametrize("seed", range(4))
def test_team_mode_teams_equal_the_all_pairs_teams_on_random_offices(seed: int) -> None:
    """On random office maps the graph is bit for bit the all-pairs one: the same teams."""
    geo = GridGeometry(width=200, height=120, resolution_m=0.1)
    rng = np.random.default_rng(seed)
    cells = _offices(rng, geo)
    free = np.argwhere(cells == FREE)
    picked = free[rng.choice(len(free), 14, replace=False)]
    xy = (picked[:, ::-1] + 0.5) * geo.resolution_m
    graph = _team_mode(geo).graph(cells, _ugvs(xy))
    full = _all_pairs_graph(cells, geo, xy, 0.1)
    np.testing.assert_array_equal(graph.distances_m, full.distances_m)
    assert bool((full.distances_m > pair_distances(xy) + 1e-9).any())  # walls in between
    config = TeamFormationConfig(mode="auto", split_distance_m=4.0)
    assert form_teams(graph, {}, config) == form_teams(full, {}, config)


def test_a_plan_times_the_graph_apart_within_team_formation() -> None:
    """``team_graph`` (Eq. 9-10) is timed on its own and is part of ``teams``."""
    cells = _walled()
    unknown = np.full_like(cells, UNKNOWN)
    plan = _team_mode(GEO).plan(
        cells, unknown, _ugvs(XY), allocator=make_allocator("ip"), mavs={}
    )  # fmt: skip
    assert 0.0 < plan.timings_s["team_graph"] <= plan.timings_s["teams"]
