"""The UGV+MAV iteration: MAV frontiers from the elevated layer, the air map, one program."""

from __future__ import annotations

import numpy as np
import pytest

from coordinator.allocation import make_allocator, violations
from coordinator.elevated_goals import air_map, mav_frontier_goals
from coordinator.errors import CoordinatorError
from coordinator.exploration import ExplorationConfig
from coordinator.iteration_plan import RobotState
from coordinator.services.team import MavTeam, natural_key
from coordinator.team_config import TeamConfig
from coordinator.team_planning import TeamPlanner
from coordinator.team_problem import MavStatus
from coordinator.utility import floor_utility, footprint_utility
from protocol.grid import FREE, OCCUPIED, UNKNOWN, GridGeometry
from protocol.messages import DETECTED

GEO = GridGeometry(width=40, height=20, resolution_m=0.1)


def _room() -> tuple[np.ndarray, np.ndarray]:
    """A 4 m x 2 m room, its left half explored; a desk at x 1.0-1.6 m seen by the sonar."""
    floor = np.full((GEO.height, GEO.width), UNKNOWN, dtype=np.int8)
    floor[:, :25] = FREE
    floor[[0, -1], :] = OCCUPIED
    floor[:, [0, -1]] = OCCUPIED
    floor[8:13, 10:16] = OCCUPIED  # the desk, as the UGV's laser sees it
    elevated = np.full_like(floor, UNKNOWN)
    elevated[8:13, 10:16] = DETECTED
    return floor, elevated


def test_detected_groups_are_passive_frontiers_until_part_is_mapped() -> None:
    """An untouched detected region is a passive MAV frontier; once a cell of it is mapped
    the rest is an active one (the unmapped contour of a blob being mapped)."""
    _, elevated = _room()
    goals = mav_frontier_goals(elevated, GEO, spacing_m=0.3, max_goals=10)
    assert goals and {g.kind for g in goals} == {"mav_passive"}
    assert all(elevated[g.cell[1], g.cell[0]] == DETECTED for g in goals)
    elevated[8:13, 10:12] = 100
    kinds = {g.kind for g in mav_frontier_goals(elevated, GEO, spacing_m=0.3, max_goals=10)}
    assert kinds == {"mav_active"}
    assert len(mav_frontier_goals(elevated, GEO, spacing_m=0.05, max_goals=3)) == 3


def test_the_air_map_frees_desks_and_keeps_walls() -> None:
    """MAVs fly over what the elevated layer knows to be a surface, never through a wall."""
    floor, elevated = _room()
    air = air_map(floor, elevated)
    assert (air[8:13, 10:16] == FREE).all() and (air[0] == OCCUPIED).all()
    assert air[5, 30] == UNKNOWN


def test_floor_utility_counts_unknown_cells_behind_no_wall() -> None:
    """A goal at the explored edge sees unknown floor; one walled in sees none."""
    floor, _ = _room()
    near_edge, walled = (24, 5), (3, 3)
    floor[1:6, 1:6] = OCCUPIED
    floor[2:5, 2:5] = FREE
    values = floor_utility(floor, GEO, [near_edge, walled], range_m=2.0, rays=16)
    assert values[0] > 0 and values[1] == 0


def test_floor_utility_is_the_same_goal_by_goal_as_in_batches() -> None:
    """More goals than one batch casts: each value is bit-identical to the goal cast alone."""
    rng = np.random.default_rng(5)
    geo = GridGeometry(width=120, height=90, resolution_m=0.05)
    floor = rng.choice(
        np.array([FREE, OCCUPIED, UNKNOWN], dtype=np.int8), size=(90, 120), p=[0.6, 0.1, 0.3]
    )
    cells = [(int(rng.integers(0, 120)), int(rng.integers(0, 90))) for _ in range(300)]
    together = floor_utility(floor, geo, cells, range_m=4.0, rays=16)
    alone = [floor_utility(floor, geo, [c], range_m=4.0, rays=16)[0] for c in cells]
    assert together.tobytes() == np.array(alone).tobytes()


def test_footprint_utility_counts_the_cells_to_map_in_each_square() -> None:
    """Against a count cell by cell, squares cut by the grid's edges included."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        h, w = (int(v) for v in rng.integers(1, 40, 2))
        todo = rng.random((h, w)) < rng.random()
        r = int(rng.integers(1, 12))
        cells = [(int(rng.integers(0, w)), int(rng.integers(0, h))) for _ in range(5)]
        expected = [
            sum(
                bool(todo[y, x])
                for y in range(max(0, cy - r), min(h, cy + r + 1))
                for x in range(max(0, cx - r), min(w, cx + r + 1))
            )
            for cx, cy in cells
        ]
        assert footprint_utility(todo, cells, r).tolist() == expected


def _robots() -> list[RobotState]:
    return [
        RobotState(agent_id="ugv1", kind="ugv", x_m=0.5, y_m=1.0),
        RobotState(agent_id="mav1", kind="mav", x_m=0.5, y_m=1.0),
    ]


@pytest.mark.parametrize("allocator", ["ip", "incremental", "nearest"])
def test_one_program_for_both_layers(allocator: str) -> None:
    """The passive MAV gets a MAV goal on the desk that a UGV can see (Eq. 7), the plan
    routes it through the air, and every constraint holds."""
    floor, elevated = _room()
    planner = TeamPlanner(GEO, ExplorationConfig(), TeamConfig(sight_range_m=3.0))
    mavs = {"mav1": MavStatus(state="passive", follows="ugv1")}
    plan = planner.plan(floor, elevated, _robots(), allocator=make_allocator(allocator), mavs=mavs)
    problem, allocation = plan.problem, plan.allocation
    assert problem.robot_ids == ("ugv1", "mav1")
    assert {g.kind for g in problem.goals} >= {"ugv", "mav_passive"}
    assert plan.watch_goals and all(not problem.goals[j].for_mav for j in plan.watch_goals)
    if allocator != "nearest":
        assert violations(problem, allocation) == []
    index = allocation.goal_of["mav1"]
    assert index is not None and problem.goals[index].for_mav
    path = plan.path_for("mav1")
    assert path is not None and path[-1] == problem.goals[index].cell
    air = air_map(floor, elevated)
    assert all(air[iy, ix] == FREE for ix, iy in path)
    assert plan.any_reachable


def test_a_passive_mav_must_follow_a_ugv_of_the_iteration() -> None:
    """A passive MAV paired with a robot that is not here is a clear error."""
    floor, elevated = _room()
    planner = TeamPlanner(GEO, ExplorationConfig())
    with pytest.raises(CoordinatorError, match="follows 'ugv9'"):
        planner.plan(
            floor,
            elevated,
            _robots(),
            allocator=make_allocator("ip"),
            mavs={"mav1": MavStatus(state="passive", follows="ugv9")},
        )


def test_pairing_is_natural_order_and_survives_a_lost_ugv() -> None:
    """mav1..mav3 pair round-robin with ugv1, ugv2 (ugv10 sorts last); a MAV whose UGV is
    gone pairs with the nearest UGV left."""
    assert sorted(["mav10", "mav2", "mav1"], key=natural_key) == ["mav1", "mav2", "mav10"]
    team = MavTeam()
    robots = [
        RobotState(agent_id=i, kind="ugv" if i.startswith("u") else "mav", x_m=x, y_m=0.0)
        for i, x in [("ugv1", 0.0), ("ugv2", 5.0), ("mav1", 0.0), ("mav2", 5.0), ("mav3", 1.0)]
    ]
    status = team.pair(robots)
    assert {m: s.follows for m, s in status.items()} == {
        "mav1": "ugv1",
        "mav2": "ugv2",
        "mav3": "ugv1",
    }
    status = team.pair([r for r in robots if r.agent_id != "ugv1"])
    assert status["mav1"].follows == "ugv2" and status["mav3"].follows == "ugv2"


def test_pockets_are_walled_in_unknown_regions_only() -> None:
    """A desk as a laser sees it (occupied outline, unknown inside) is a pocket goal worth
    its inside; unknown floor open to free floor, the map's unknown border and a pocket too
    large are not; a pocket seen from above is done."""
    from coordinator.elevated_goals import pocket_goals, pocket_sizes

    floor = np.full((GEO.height, GEO.width), FREE, dtype=np.int8)
    floor[[0, -1], :] = UNKNOWN  # outside the building: touches the border
    floor[5:10, 5:12] = OCCUPIED
    floor[6:9, 6:11] = UNKNOWN  # the desk's inside: 15 cells
    floor[12:16, 25:35] = UNKNOWN  # unexplored floor, next to free cells
    elevated = np.full_like(floor, UNKNOWN)
    goals = pocket_goals(floor, elevated, GEO, max_area_m2=1.0)
    assert [g.kind for g in goals] == ["mav_passive"]
    (goal,) = goals
    assert 6 <= goal.cell[1] <= 8 and 6 <= goal.cell[0] <= 10
    assert pocket_sizes(floor, elevated)[goal.frontier_id] == 15
    assert pocket_goals(floor, elevated, GEO, max_area_m2=0.1) == []
    elevated[6:9, 6:11] = 100
    assert pocket_goals(floor, elevated, GEO, max_area_m2=1.0) == []
