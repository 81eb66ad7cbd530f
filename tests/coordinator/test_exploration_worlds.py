"""Whole explorations of built-in worlds with the coarse planner, against today's results.

``tests/data/explore_baseline.json`` holds the exact planner's results for every built-in
world and seeds 0-4 (and how they were produced). Each run here makes the coarse planner the
default (as the one-line switch in ``ExplorationConfig`` would) and checks that the run
completes, covers the floor (>= 0.98, or what the exact planner covers where the floor holds
free cells no robot of 0.2 m can reach or see), and drives no more than 3 % farther. The
runs are heavy, so a few (world, seed) pairs are tested, one per world at 0.05 m and 0.1 m
resolution; ``benchmarks/bench_explore.py --worlds`` runs every pair.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from coordinator.exploration import ExplorationConfig
from sims.explore import explore
from sims.fleet import ExploreScenario

BASELINE = Path(__file__).resolve().parents[1] / "data" / "explore_baseline.json"
TESTED = [("room_with_corner", 4), ("corridor", 0), ("loop_with_corridor", 2),
          ("aws_small_house", 0)]  # fmt: skip
DISTANCE_SLACK = 1.03
COVERAGE = 0.98


def baseline(world: str, seed: int) -> dict[str, Any]:
    """Today's (exact planner) result for the pair."""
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


@pytest.mark.parametrize(("world", "seed"), TESTED)
def test_coarse_planner_explores_as_well(
    world: str, seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Completes, covers the floor, and drives at most 3 % more than the exact planner."""
    defaults = ExplorationConfig.__init__.__kwdefaults__
    assert defaults is not None
    monkeypatch.setitem(defaults, "planner", "coarse")
    assert ExplorationConfig().planner == "coarse"
    summary = explore(ExploreScenario(world=world, seed=seed)).summary()
    today = baseline(world, seed)
    assert summary["completed"]
    assert summary["coverage"]["floor"] >= min(COVERAGE, today["floor_coverage"] - 0.001)
    assert summary["total_distance_m"] <= DISTANCE_SLACK * today["total_distance_m"]
