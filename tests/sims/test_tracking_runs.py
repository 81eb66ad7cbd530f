"""Tracking runs as a library call: the runner registry, results and their serialisation."""

from __future__ import annotations

import threading

import pytest

from coordinator.tracking.registry import SOLVERS
from sims.errors import TrackingRunError
from sims.tracking_runs import RUNNERS, TrackConfig, TrackRun, run_track
from sims.tracking_sim import TrackScenario

SMALL = TrackScenario(robots=4, targets=10, steps=4, area_m=40.0, motion="plume", fov="circle")


def _outcome(run: TrackRun) -> list[tuple[int, int, int]]:
    return [(s.tracked, s.predicted_covered, s.rounds) for s in run.steps]


def test_runners_are_the_solvers_then_p2p() -> None:
    """The track command's registry is the coordinator's solver registry plus p2p."""
    assert list(RUNNERS) == [*SOLVERS, "p2p"]


def test_unknown_algorithm_names_the_runners() -> None:
    """An algorithm no runner has is refused with the choices listed."""
    with pytest.raises(TrackingRunError, match="optimal, local, greedy, random, lp, p2p"):
        TrackConfig(algorithm="cplex")


@pytest.mark.parametrize("algorithm", list(SOLVERS))
def test_same_seed_same_run(algorithm: str) -> None:
    """Every centralized runner gives the identical steps for one seed."""
    cfg = TrackConfig(scenario=SMALL, algorithm=algorithm, seed=4)
    assert _outcome(run_track(cfg)) == _outcome(run_track(cfg))


def test_p2p_run_equals_the_local_run(endpoint: str) -> None:
    """The peer-to-peer runner reproduces the centralized local run step by step."""
    local = run_track(TrackConfig(scenario=SMALL, algorithm="local", h=1, seed=3))
    p2p = run_track(TrackConfig(scenario=SMALL, algorithm="p2p", h=1, seed=3, endpoint=endpoint))
    assert _outcome(p2p) == _outcome(local)
    assert all(s.bytes_sent > 0 and s.bytes_received > 0 for s in p2p.steps)
    assert all(s.bytes_sent == s.bytes_received == 0 for s in local.steps)


def test_rows_and_summary_have_the_interface_fields() -> None:
    """steps.csv columns and summary.json keys are the documented ones."""
    run = run_track(TrackConfig(scenario=SMALL, algorithm="greedy"))
    assert list(run.rows()[0]) == [
        "step",
        "tracked",
        "predicted_covered",
        "solve_time_s",
        "rounds",
        "bytes_sent",
        "bytes_received",
    ]
    doc = run.to_dict()
    assert list(doc) == [
        "algorithm",
        "robots",
        "targets",
        "steps",
        "motion",
        "fov",
        "seed",
        "h",
        "tracked_mean",
        "tracked_min",
        "tracked_max",
        "solve_time_s_mean",
        "rounds_per_step",
        "bytes_sent_per_step",
    ]
    assert doc["tracked_min"] <= doc["tracked_mean"] <= doc["tracked_max"]
    assert run.completed


def test_a_stopped_run_has_no_steps_and_no_summary() -> None:
    """A stop set before the first step ends the run at once; there is nothing to summarise."""
    stop = threading.Event()
    stop.set()
    run = run_track(TrackConfig(scenario=SMALL, algorithm="greedy"), stop=stop)
    assert run.steps == () and not run.completed
    with pytest.raises(TrackingRunError, match="before its first step"):
        run.to_dict()
