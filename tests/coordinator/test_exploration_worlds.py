"""Whole explorations of built-in worlds with today's fleet, against the recorded results.

``tests/data/explore_baseline.json`` holds the results of the fleet before issue 9 (exact
planner, agents re-planning on the fine grid) for every built-in world and seeds 0-4. Today
the coarse planner plans and the agents drive its paths. Each tested run must complete and
cover the floor (>= 0.98, or what the baseline covers where the floor holds free cells no
robot of 0.2 m can reach or see), and every path an agent drives must be as short as the
exact fine-grid planner's on the same map (within the refinement's stated tolerance).

Why the paths and not the run's total distance: with the nearest allocator three UGVs convoy
and choose among equally short paths, so a different (equally short) path early on changes
which frontiers open and the whole run after it. Measured when agents started driving the
coordinator's paths: 531 driven paths against the exact planner's on the same map, length
ratio 0.9999995-1.0000006; run totals over seeds 0-4 from 0.89x to 1.94x the baseline, while
over seeds 5-14 of corridor and room_with_corner the totals moved +0.6 % and -0.2 %
(``benchmarks/bench_explore.py --worlds`` prints every pair).
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.explorer import ExplorerAgent
from gridmap.planning import GridPathPlanner
from protocol.messages import Assignment
from sims.explore import explore
from sims.scenario import ExploreScenario

BASELINE = Path(__file__).resolve().parents[1] / "data" / "explore_baseline.json"
TESTED = [("room_with_corner", 4), ("corridor", 0), ("loop_with_corridor", 2),
          ("aws_small_house", 0)]  # fmt: skip
COVERAGE = 0.98
#: The refinement's tolerance (docs/planning.md): at most 15 % + 1 planning cell longer.
PATH_SLACK = 1.15


def baseline(world: str, seed: int) -> dict[str, Any]:
    """The recorded result for the pair."""
    runs = json.loads(BASELINE.read_text())["runs"]
    (run,) = [r for r in runs if r["world"] == world and r["seed"] == seed]
    return dict(run)


def test_the_baseline_covers_every_world() -> None:
    """The baseline holds seeds 0-4 of every built-in world."""
    from sims.worlds import world_names

    runs = json.loads(BASELINE.read_text())["runs"]
    assert {(r["world"], r["seed"]) for r in runs} == {
        (w, s) for w in world_names() for s in range(5)
    }


def _length(path: list[tuple[float, float]]) -> float:
    return sum(math.dist(a, b) for a, b in itertools.pairwise(path))


@pytest.mark.parametrize(("world", "seed"), TESTED)
def test_todays_fleet_explores_as_well(
    world: str, seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Completes, covers the floor, and drives the coordinator's paths, each as short as the
    exact planner's from the same pose on the same map."""
    followed: list[tuple[float, float]] = []  # (driven path length, exact shortest length)
    planned_path = ExplorerAgent._planned_path

    def spy(agent: ExplorerAgent, order: Assignment) -> list[tuple[float, float]] | None:
        path = planned_path(agent, order)
        if path is not None and agent._coord_seq() >= order.map_seq:
            cells = np.maximum(agent.coord_map.cells, agent.own_cells)
            goal = (order.goal_x_m, order.goal_y_m)
            exact = GridPathPlanner(agent.planner.robot_radius_m).plan(
                cells, agent.geometry, path[0], goal
            )
            assert exact is not None, "the coordinator's goal is unreachable on its own map"
            followed.append((_length(path), _length(exact)))
        return path

    monkeypatch.setattr(ExplorerAgent, "_planned_path", spy)
    summary = explore(ExploreScenario(world=world, seed=seed)).summary()
    recorded = baseline(world, seed)
    assert summary["completed"]
    assert summary["coverage"]["floor"] >= min(COVERAGE, recorded["floor_coverage"] - 0.001)
    assert len(followed) >= summary["iterations"]  # agents drove the coordinator's paths
    cell = summary["planning_cell_m"]
    for driven, shortest in followed:
        assert driven >= shortest * (1 - 1e-5)  # float32 coordinates on the wire
        assert driven <= PATH_SLACK * shortest + cell + 1e-6
