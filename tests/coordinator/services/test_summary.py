"""summary.json's mission time and coverage over time, from a real run's result."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest

from coordinator.services.summary import build_summary
from sims.fleet import run_in_process, run_processes
from sims.scenario import ExploreScenario
from sims.worlds import load_world
from tests.sims.small_world import write_two_rooms


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A small two-room world."""
    return str(write_two_rooms(tmp_path_factory.mktemp("world")))


def _summary(world: str, *, processes: bool) -> dict[str, object]:
    scenario = ExploreScenario(world=world, ugvs=2, seed=2)
    run = run_processes if processes else run_in_process
    result = run(scenario)
    return build_summary(
        result, load_world(world), world=world, seed=scenario.seed, allocator="nearest"
    )


def test_mission_time_lies_between_the_longest_and_the_summed_drive(world: str) -> None:
    """Robots drive in parallel: mission time >= longest drive / speed, <= the sum / speed."""
    summary = _summary(world, processes=False)
    speed = ExploreScenario(world=world).speed_mps
    distances = [a["distance_m"] for a in summary["agents"]]  # type: ignore[attr-defined]
    mission = summary["mission_time_s"]
    assert isinstance(mission, float)
    assert max(distances) / speed - 1e-6 <= mission <= sum(distances) / speed + 1e-6


def test_coverage_over_time_rises_to_the_final_coverage(world: str) -> None:
    """One entry per map state, non-decreasing in coverage and mission time, ending at
    coverage.floor."""
    summary = _summary(world, processes=False)
    rows = summary["coverage_over_time"]
    assert isinstance(rows, list)
    assert len(rows) == summary["iterations"] + 1  # type: ignore[operator]
    assert [r["iteration"] for r in rows] == list(range(len(rows)))
    for before, after in itertools.pairwise(rows):
        assert after["floor"] >= before["floor"]
        assert after["mission_time_s"] >= before["mission_time_s"]
    assert rows[-1]["floor"] == summary["coverage"]["floor"]  # type: ignore[index]
    assert rows[-1]["mission_time_s"] == summary["mission_time_s"]


def test_time_series_are_the_same_across_processes(world: str) -> None:
    """The processes' result file carries the series: the same summary fields in both modes."""
    here, there = _summary(world, processes=False), _summary(world, processes=True)
    for key in ("mission_time_s", "coverage_over_time", "iterations", "total_distance_m"):
        assert here[key] == there[key], key


def test_no_known_map_no_coverage(world: str) -> None:
    """A deployed coordinator without a prior map reports coverage as null."""
    result = run_in_process(ExploreScenario(world=world, ugvs=1, seed=0, max_iterations=2))
    summary = build_summary(result, None, world=world, seed=None, allocator="nearest")
    assert summary["coverage"] == {"floor": None, "elevated": None, "total": None}
    # A deployed coordinator's summary says why its run stopped, as tandem-sim's does.
    assert summary["completed"] is False and summary["stopped"] == "max_iterations"
    assert summary["coverage_over_time"] is None
    assert Path(world).is_file()


def test_summary_names_the_planning_cell(world: str) -> None:
    """planning_cell_m is the coarse planner's block side, recorded in both modes."""
    here, there = _summary(world, processes=False), _summary(world, processes=True)
    assert here["planning_cell_m"] == there["planning_cell_m"]
    cell = here["planning_cell_m"]
    assert isinstance(cell, float) and cell >= 0.1  # at least the map's 0.1 m resolution


def test_elevated_and_total_coverage_count_both_layers(world: str) -> None:
    """coverage.elevated is the mapped share of the surface cells given; total weighs the
    floor and the elevated layer by their cell counts; nothing to map counts as done."""
    import numpy as np

    from coordinator.services.summary import elevated_coverage
    from gridmap.map_server import load_map

    result = run_in_process(ExploreScenario(world=world, ugvs=1, seed=0, max_iterations=2))
    truth = load_map(world)
    surface = np.zeros(result.cells.shape, dtype=bool)
    surface[0, :4] = True
    result.elevated_cells = np.full(result.cells.shape, -1, dtype=np.int8)
    result.elevated_cells[0, :1] = 100
    result.elevated_cells[0, 1:2] = 50  # detected, not mapped: not covered
    assert elevated_coverage(result, surface) == 0.25
    assert elevated_coverage(result, np.zeros_like(surface)) == 1.0
    summary = build_summary(result, truth, world=world, seed=0, allocator="ip", surface=surface)
    floor, elevated, total = (summary["coverage"][k] for k in ("floor", "elevated", "total"))
    assert elevated == 0.25 and min(floor, elevated) <= total <= max(floor, elevated)
