"""Eq. 10's path lengths asked only for the pairs that need them (Dewan et al. 2013 §IV)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from coordinator.exploration import ExplorationConfig
from coordinator.iteration_plan import RobotState
from coordinator.team_graph import UgvGraph, planner_path_lengths, ugv_visibility
from coordinator.team_mode import TeamModePlanner
from coordinator.teams import TeamFormationConfig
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


def test_team_mode_graph_equals_the_all_pairs_graph() -> None:
    """The team-mode graph (occluded pairs only) has the distances of the all-pairs one."""
    cells = _walled()
    ugvs = [
        RobotState(agent_id=f"ugv{i + 1}", kind="ugv", x_m=float(x), y_m=float(y))
        for i, (x, y) in enumerate(XY)
    ]
    planner = TeamModePlanner(
        GEO, ExplorationConfig(robot_radius_m=0.1), None, TeamFormationConfig(mode="auto"),
        _NoMaps(),
    )  # fmt: skip
    graph = planner.graph(cells, ugvs)
    seen = ugv_visibility(cells == OCCUPIED, GEO, XY)
    full = UgvGraph.from_positions(
        graph.ugv_ids, XY, visible=seen, path_lengths_m=planner_path_lengths(_planner(), XY)
    )
    assert not bool(seen.all())
    np.testing.assert_array_equal(graph.distances_m, full.distances_m)
