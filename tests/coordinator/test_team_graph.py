"""The team graph of Dewan et al. 2013 §IV: distances, Eq. 9-10 weights, Eq. 11 total, walls."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from coordinator.team_graph import (
    METIS_MAX_WEIGHT,
    TeamError,
    UgvGraph,
    edge_weights,
    metis_weights,
    pair_distances,
    planner_path_lengths,
    total_distance,
    ugv_visibility,
)
from coordinator.teams import TeamFormationConfig, form_teams
from gridmap.coarse_planner import CoarsePlanner
from protocol.grid import FREE, OCCUPIED, GridGeometry

AUTO = TeamFormationConfig(mode="auto", split_distance_m=20.0)


def _graph(xy: npt.ArrayLike) -> UgvGraph:
    points = np.asarray(xy, dtype=np.float64)
    return UgvGraph.from_positions([f"u{i}" for i in range(len(points))], points)


def _two_groups(rng: np.random.Generator, n_a: int, n_b: int, gap_m: float) -> UgvGraph:
    a = rng.normal(0.0, 1.5, (n_a, 2))
    b = rng.normal(0.0, 1.5, (n_b, 2)) + np.array([gap_m, 0.0])
    return _graph(np.vstack([a, b]))


# -- the graph (Eq. 9-11) --------------------------------------------------------------------


def test_distances_are_straight_when_visible_and_path_lengths_otherwise() -> None:
    """Eq. 10: d_ij is ||v_i - v_j|| for visible pairs and p_ij for occluded ones."""
    xy = np.array([[0.0, 0.0], [3.0, 4.0], [6.0, 8.0]])
    visible = np.array([[1, 1, 0], [1, 1, 1], [0, 1, 1]], dtype=bool)
    asked: list[tuple[int, int]] = []

    def paths(i: int, j: int) -> float:
        asked.append((i, j))
        return 14.0 if i < j else 12.5  # direction-dependent, as a planner's may be

    d = pair_distances(xy, visible=visible, path_lengths_m=paths)
    assert d[0, 1] == pytest.approx(5.0)
    assert d[1, 2] == pytest.approx(5.0)
    assert d[0, 2] == d[2, 0] == pytest.approx(12.5)  # the shorter direction
    assert sorted(asked) == [(0, 2), (2, 0)]  # only occluded pairs are asked


def test_occluded_pair_without_path_lengths_is_an_error() -> None:
    """A pair that does not see each other needs p_ij."""
    visible = np.array([[1, 0], [0, 1]], dtype=bool)
    with pytest.raises(TeamError, match="UGVs 0 and 1 do not see each other"):
        pair_distances([[0, 0], [1, 0]], visible=visible)


def test_total_distance_counts_each_pair_once() -> None:
    """Eq. 11: D sums d_ij over unordered pairs."""
    d = pair_distances([[0, 0], [3, 0], [3, 4]])
    assert total_distance(d) == pytest.approx(3 + 5 + 4)
    assert _graph([[0, 0], [3, 0], [3, 4]]).total_distance_m == pytest.approx(12.0)


def test_weights_follow_eq9_and_integer_weights_keep_their_ratios() -> None:
    """w = exp(-d); the METIS weights are those times one common factor (to rounding)."""
    d = pair_distances([[0, 0], [1, 0], [4, 0]])
    w = edge_weights(d)
    assert w[0, 1] == pytest.approx(math.exp(-1.0))
    assert w[0, 2] == pytest.approx(math.exp(-4.0))
    assert np.all(np.diagonal(w) == 0)
    iw = metis_weights(d)
    assert iw[0, 1] == METIS_MAX_WEIGHT
    assert iw[0, 2] / iw[0, 1] == pytest.approx(math.exp(-3.0), rel=1e-8)
    assert np.array_equal(iw, iw.T)


def test_far_pairs_are_floored_at_weight_one_and_no_path_gets_no_edge() -> None:
    """Underflow: pairs ~20 m beyond the closest weigh 1 in METIS; d = inf weighs 0."""
    d = pair_distances([[0, 0], [1, 0], [100, 0], [1000, 0]])
    assert edge_weights(d)[0, 3] == 0.0  # exp(-1000) underflows in float64
    iw = metis_weights(d)
    assert iw[0, 2] == iw[0, 3] == iw[2, 3] == 1
    d[0, 3] = d[3, 0] = math.inf
    assert metis_weights(d)[0, 3] == 0
    assert edge_weights(d)[0, 3] == 0.0


def test_far_groups_still_split_beyond_the_floor() -> None:
    """Groups 500 m apart (every cross weight floored) are still separated."""
    rng = np.random.default_rng(3)
    graph = _two_groups(rng, 4, 5, 500.0)
    teams = form_teams(graph, {}, AUTO)
    assert teams.k == 2
    assert {teams.team_of[f"u{i}"] for i in range(4)} != {
        teams.team_of[f"u{i}"] for i in range(4, 9)
    }
    assert len({teams.team_of[f"u{i}"] for i in range(4)}) == 1


def test_length_scale_widens_the_weights() -> None:
    """exp(-d / L): with L = 10 m a 20 m pair is no longer floored."""
    d = pair_distances([[0, 0], [1, 0], [21, 0]])
    assert metis_weights(d, 10.0)[0, 2] == round(METIS_MAX_WEIGHT * math.exp(-2.0))


def test_visibility_and_planner_paths_through_a_wall() -> None:
    """vib_ij from line of sight on the grid, p_ij from the coarse planner around a wall."""
    geometry, cells = _walled_map()
    blocked = cells == OCCUPIED
    xy = np.array([[2.0, 4.0], [2.0, 6.0], [8.0, 6.0]])  # a wall at y = 5 m, door at x = 9 m
    seen = ugv_visibility(blocked, geometry, xy)
    assert not seen[0, 1] and seen[1, 2] and np.all(np.diagonal(seen))
    planner = CoarsePlanner(geometry, 0.1)
    planner.update(cells)
    paths = planner_path_lengths(planner, xy)
    assert paths[0, 1] > 12.0  # round by the door, not 2 m through the wall
    d = pair_distances(xy, visible=seen, path_lengths_m=paths)
    assert d[0, 1] == pytest.approx(min(paths[0, 1], paths[1, 0]))
    assert d[1, 2] == pytest.approx(6.0)
    assert not ugv_visibility(blocked, geometry, xy, range_m=5.0)[1, 2]


def _walled_map() -> tuple[GridGeometry, npt.NDArray[np.int8]]:
    geometry = GridGeometry(width=100, height=100, resolution_m=0.1)
    cells = np.full((100, 100), FREE, dtype=np.int8)
    cells[[0, -1], :] = OCCUPIED
    cells[:, [0, -1]] = OCCUPIED
    cells[50, :85] = OCCUPIED  # the wall; the door is x in [8.5, 9.9] m
    return geometry, cells


def test_wall_separates_groups_that_are_close_in_a_straight_line() -> None:
    """Two groups 2 m apart on either side of a wall (door far away) become two teams."""
    geometry, cells = _walled_map()
    blocked = cells == OCCUPIED
    south = [[1.5, 4.0], [2.5, 4.2], [1.8, 3.6]]
    north = [[1.5, 6.0], [2.4, 5.9], [2.0, 6.6]]
    xy = np.array(south + north)
    planner = CoarsePlanner(geometry, 0.1)
    planner.update(cells)
    graph = UgvGraph.from_positions(
        [f"u{i}" for i in range(6)],
        xy,
        visible=ugv_visibility(blocked, geometry, xy),
        path_lengths_m=planner_path_lengths(planner, xy),
    )
    teams = form_teams(graph, {}, TeamFormationConfig(mode="auto", split_distance_m=8.0))
    assert teams.k == 2
    assert len({teams.team_of[u] for u in ("u0", "u1", "u2")}) == 1
    assert len({teams.team_of[u] for u in ("u3", "u4", "u5")}) == 1
    assert teams.team_of["u0"] != teams.team_of["u3"]
    # Without the wall, Euclidean distances keep them in one team.
    assert form_teams(_graph(xy), {}, TeamFormationConfig(mode="auto", split_distance_m=8.0)).k == 1
