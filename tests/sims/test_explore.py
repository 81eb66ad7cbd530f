"""End-to-end exploration runs: in one process, across processes, with faults."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cli.sim import main as sim_main
from coordinator.services.exploration import IterationInfo
from coordinator.services.summary import floor_coverage
from protocol.grid import FREE
from sims.errors import SimError
from sims.fleet import run_in_process, run_processes
from sims.scenario import ExploreScenario
from sims.worlds import load_world
from tests.sims.small_world import write_two_rooms

STARTS = ((1.0, 1.5), (1.0, 2.2))


@pytest.fixture
def world(tmp_path: Path) -> str:
    """A small two-room world."""
    return str(write_two_rooms(tmp_path))


def test_in_process_run_explores_everything(world: str) -> None:
    """Two UGVs in one process map all reachable floor and stop when no frontier is left."""
    seen: list[IterationInfo] = []
    scenario = ExploreScenario(world=world, ugvs=2, starts=STARTS)
    result = run_in_process(scenario, progress=seen.append)
    assert result.completed
    assert result.iterations == len(seen) > 0
    assert floor_coverage(result, load_world(world)) > 0.99
    assert all(r.distance_m > 0 for r in result.agents.values())
    assert not result.rejected


def test_same_seed_same_result_in_one_and_many_processes(world: str) -> None:
    """iterations and every agent's distance agree between the two deployment modes."""
    scenario = ExploreScenario(world=world, ugvs=2, seed=3)
    one = run_in_process(scenario)
    many = run_processes(scenario, timeout_s=240)
    assert one.completed and many.completed
    assert one.iterations == many.iterations
    assert {a: r.distance_m for a, r in one.agents.items()} == pytest.approx(
        {a: r.distance_m for a, r in many.agents.items()}, abs=1e-9
    )
    np.testing.assert_array_equal(one.cells, many.cells)


def test_cli_writes_summary_and_map(world: str, tmp_path: Path) -> None:
    """tandem-sim explore writes summary.json with the interface's fields, and map.png."""
    out = tmp_path / "out"
    code = sim_main(
        [
            "explore",
            "--world",
            world,
            "--ugv",
            "2",
            "--allocator",
            "nearest",
            "--seed",
            "1",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "world",
        "seed",
        "allocator",
        "completed",
        "iterations",
        "total_distance_m",
        "agents",
        "coverage",
        "iteration_time_s",
        "allocation_time_s",
        "wall_time_s",
    ):
        assert key in summary
    assert summary["completed"] is True and summary["seed"] == 1
    assert 0.99 < summary["coverage"]["floor"] <= 1.0
    assert summary["total_distance_m"] == pytest.approx(
        sum(a["distance_m"] for a in summary["agents"]), abs=1e-5
    )
    assert set(summary["iteration_time_s"]) == {"median", "p95", "max"}
    assert (out / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_max_iterations_stops_incomplete(world: str, tmp_path: Path) -> None:
    """A run cut by --max-iterations reports completed: false and exits 1."""
    out = tmp_path / "out"
    code = sim_main(
        [
            "explore",
            "--world",
            world,
            "--ugv",
            "1",
            "--max-iterations",
            "1",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    summary = json.loads((out / "summary.json").read_text())
    assert code == 1 and summary["completed"] is False and summary["iterations"] == 1
    assert summary["coverage"]["floor"] < 1.0


def test_unknown_world_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown world name exits 2 and lists the built-in worlds."""
    assert sim_main(["explore", "--world", "atlantis", "--no-progress"]) == 2
    assert "room_with_corner" in capsys.readouterr().err


def test_negative_seed_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    """A negative --seed exits 2 with a message naming the seed (numpy cannot seed from it)."""
    assert sim_main(["explore", "--world", "corridor", "--seed", "-1", "--no-progress"]) == 2
    assert "seed must be >= 0" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["speed_mps", "laser_range_m", "horizon_m", "sense_step_m"])
def test_scenario_rejects_non_finite_parameters(name: str) -> None:
    """A NaN or non-positive vehicle parameter in a scenario is rejected by name."""
    for value in (float("nan"), 0.0):
        with pytest.raises(SimError, match=name):
            fields: dict[str, Any] = {name: value}
            dataclasses.replace(ExploreScenario(world="corridor"), **fields)


def test_known_cells_agree_with_ground_truth(world: str) -> None:
    """Every cell the fleet mapped as free is free in the ground truth."""
    result = run_in_process(ExploreScenario(world=world, ugvs=1, starts=STARTS[:1]))
    truth = load_world(world)
    assert bool(np.all(truth.cells[result.cells == FREE] == FREE))
