"""Executing watchman plans with simulated robots over the bus."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from cli.sim import main as sim_main
from coordinator.watchman import (
    DepotMode,
    InspectionProblem,
    WatchmanPlan,
    load_problem,
    make_solver,
    plan_inspection,
)
from sims.errors import SimError
from sims.inspection import InspectionScenario, execute_plan, routes_from_plan

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "watchman"


@pytest.fixture(scope="module")
def room_plan() -> tuple[InspectionProblem, WatchmanPlan]:
    """The example room planned for two robots with the heuristic."""
    problem = load_problem(EXAMPLES / "room.yaml")
    plan = plan_inspection(problem, 2, DepotMode.INTERCHANGEABLE, make_solver("heuristic", 2.0))
    return problem, plan


def test_fleet_sees_every_target_and_travels_the_plan(
    room_plan: tuple[InspectionProblem, WatchmanPlan],
) -> None:
    """Every target is seen by some robot's camera; travelled length equals planned."""
    problem, plan = room_plan
    run = execute_plan(problem, plan, InspectionScenario())
    assert run.seen == frozenset(range(len(problem.targets)))
    assert all(o.reported for o in run.robots.values())
    travelled = sum(o.travelled_m for o in run.robots.values())
    assert travelled == pytest.approx(plan.total_length, rel=1e-6)


def test_a_skipped_viewpoint_shows_as_unseen_targets(
    room_plan: tuple[InspectionProblem, WatchmanPlan],
) -> None:
    """If a robot does not fly its tour, the camera check reports the targets it missed."""
    problem, plan = room_plan
    busy = max(range(len(plan.tours)), key=lambda r: len(plan.tours[r]))
    depot = plan.paths[busy][0]
    tours = list(plan.tours)
    paths = list(plan.paths)
    tours[busy], paths[busy] = (), (depot, depot)
    lazy = dataclasses.replace(plan, tours=tuple(tours), paths=tuple(paths))
    run = execute_plan(problem, lazy, InspectionScenario())
    assert run.seen < frozenset(range(len(problem.targets)))


def test_routes_stop_at_each_viewpoint(room_plan: tuple[InspectionProblem, WatchmanPlan]) -> None:
    """Each route has one camera stop per viewpoint of its tour, at that viewpoint."""
    problem, plan = room_plan
    for route, tour in zip(routes_from_plan(problem, plan).values(), plan.tours, strict=True):
        assert route.stop_ids.tolist() == list(tour)
        for k, vid in zip(route.stops.tolist(), tour, strict=True):
            v = problem.viewpoints[vid]
            assert tuple(route.path_xy[k]) == pytest.approx(v.xy)


def test_inspect_command_writes_the_table(tmp_path: Path) -> None:
    """tandem-sim inspect writes planned vs travelled per robot and exits 0 when all seen."""
    code = sim_main(
        [
            "inspect",
            str(EXAMPLES / "room.yaml"),
            "--robots",
            "2",
            "--solver",
            "heuristic",
            "--time-limit",
            "2",
            "--out",
            str(tmp_path),
        ]
    )
    summary = json.loads((tmp_path / "inspect.json").read_text())
    assert code == 0 and summary["all_targets_seen"] is True
    assert len(summary["robots"]) == 2
    assert summary["travelled_total_m"] == pytest.approx(summary["planned_total_m"], rel=1e-6)
    assert (tmp_path / "inspect.png").read_bytes()[:4] == b"\x89PNG"


def test_inspect_command_rejects_a_bad_file(tmp_path: Path) -> None:
    """A problem file with an unseen target exits 2 with a message."""
    bad = tmp_path / "bad.json"
    bad.write_text(
        json.dumps(
            {
                "environment": {"polygon": {"outer": [[0, 0], [4, 0], [4, 4], [0, 4]]}},
                "viewpoints": [[1, 1]],
                "camera": {"range_m": 0.5},
                "targets": [[3, 3]],
                "depots": [[0.5, 0.5]],
            }
        )
    )
    assert sim_main(["inspect", str(bad), "--robots", "1", "--out", str(tmp_path)]) == 2


def test_scenario_rejects_a_non_positive_speed() -> None:
    """A zero speed is refused up front instead of stalling the robot threads."""
    with pytest.raises(SimError, match="speed_mps"):
        InspectionScenario(speed_mps=0.0)


def test_inspect_command_rejects_a_bad_speed(tmp_path: Path) -> None:
    """A bad --speed-mps exits 2 before any planning or bus traffic."""
    argv = ["inspect", str(EXAMPLES / "tiny.json"), "--speed-mps", "nan", "--out", str(tmp_path)]
    assert sim_main(argv) == 2
    assert not (tmp_path / "inspect.json").exists()


def test_inspect_command_reports_an_unwritable_out(tmp_path: Path) -> None:
    """An --out below a regular file exits 2 instead of crashing."""
    blocker = tmp_path / "file.txt"
    blocker.write_text("not a folder")
    code = sim_main(
        [
            "inspect",
            str(EXAMPLES / "room.yaml"),
            "--robots",
            "1",
            "--solver",
            "heuristic",
            "--time-limit",
            "1",
            "--out",
            str(blocker / "out"),
        ]
    )
    assert code == 2
