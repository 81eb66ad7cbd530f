"""Whole UGV+MAV explorations (Dewan et al. 2013 §III) checked against the ground truth."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

from coordinator.allocation import violations
from coordinator.exploration import IterationPlan, RobotState
from coordinator.services.exploration import ExplorationCoordinator
from coordinator.visibility import line_of_sight
from protocol.grid import OCCUPIED
from sims.explore import explore
from sims.fleet import ExploreScenario, scenario_world
from sims.worlds import world_names


def _spy_plans(monkeypatch: pytest.MonkeyPatch) -> list[tuple[IterationPlan, list[RobotState]]]:
    """Every iteration's plan with the robots' positions it was made from."""
    seen: list[tuple[IterationPlan, list[RobotState]]] = []
    assign = ExplorationCoordinator._assign

    def spy(self: ExplorationCoordinator, plan: IterationPlan, robots: Any, states: Any) -> None:
        seen.append((plan, list(states)))
        assign(self, plan, robots, states)

    monkeypatch.setattr(ExplorationCoordinator, "_assign", spy)
    return seen


def test_every_active_mav_is_watched_when_it_arrives(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each iteration's allotment satisfies every constraint of the program, and every MAV
    sent to an elevated goal is, at the start of the next iteration (it flies its whole
    path), in range and true line of sight (walls of the world) of the UGV the program named
    as its watcher, standing where that UGV then is."""
    plans = _spy_plans(monkeypatch)
    scenario = ExploreScenario(world="office_desks", mavs=2, allocator="ip", seed=0)
    run = explore(scenario)
    summary = run.summary()
    assert summary["completed"] and summary["coverage"]["floor"] == 1.0
    assert summary["coverage"]["elevated"] > 0.5
    assert {a["kind"] for a in summary["agents"]} == {"ugv", "mav"}
    world = scenario_world(scenario)
    walls = np.asarray(world.floor.cells) == OCCUPIED
    geo = world.geometry
    sight_cells = 4.0 / geo.resolution_m
    checked = 0
    for (plan, _), (_, after) in itertools.pairwise(plans):
        assert violations(plan.problem, plan.allocation) == []
        where = {r.agent_id: geo.world_to_cell(r.x_m, r.y_m) for r in after}
        for mav, watcher in plan.allocation.watcher_of.items():
            if mav not in where or watcher not in where:
                continue
            index = plan.allocation.goal_of[mav]
            assert index is not None
            goal = plan.problem.goals[index]
            assert where[mav] == goal.cell, "the MAV did not arrive at its goal"
            seen = line_of_sight(walls, [where[watcher]], [goal.cell], range_cells=sight_cells)
            assert bool(seen[0, 0]), f"{watcher} does not see {mav} at {goal.cell}"
            checked += 1
    assert checked >= 3  # the run sent MAVs out, and each was watched


@pytest.mark.parametrize("world", world_names())
def test_the_ip_without_mavs_completes_every_floor_world(world: str) -> None:
    """With no MAV the program is Eq. 1 (UGVs only) and explores every built-in floor map."""
    summary = explore(ExploreScenario(world=world, allocator="ip", seed=0)).summary()
    assert summary["completed"]
    assert summary["coverage"]["elevated"] is None
    assert {a["kind"] for a in summary["agents"]} == {"ugv"}
    assert summary["coverage"]["floor"] >= 0.96  # nav2_depot: shelves no robot reaches
