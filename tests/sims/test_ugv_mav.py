"""Whole UGV+MAV explorations (Dewan et al. 2013 §III) checked against the ground truth."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from coordinator.allocation import violations
from coordinator.iteration_plan import IterationPlan, RobotState
from coordinator.services.exploration import ExplorationCoordinator
from coordinator.services.result_io import load_result
from coordinator.visibility import line_of_sight
from protocol import codec
from protocol.bus import Bus, Inbox
from protocol.bus_config import BusConfig
from protocol.grid import OCCUPIED
from protocol.messages import CoordStatus, MapDelta, Report
from sims.endpoints import free_loopback_endpoint
from sims.explore import explore
from sims.fleet_commands import agent_argv, coordinator_argv
from sims.scenario import ExploreScenario, scenario_world
from sims.starts import agent_starts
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


@pytest.mark.timeout(240)
def test_a_mav_whose_only_ugv_is_killed_waits_and_resumes(tmp_path: Path) -> None:
    """SIGKILL the one UGV of a UGV+MAV fleet (processes): the coordinator runs no iteration
    with the MAV alone (a MAV flies only where a UGV sees it) but waits; the UGV restarted,
    the run completes, and everything the MAV mapped before is in the final map."""
    scenario = ExploreScenario(world="office_desks", ugvs=1, mavs=1, seed=0, fleet="mavkill")
    world = scenario_world(scenario)
    starts = agent_starts(scenario, world.ugv_occupancy())
    endpoint = free_loopback_endpoint()
    result_path = tmp_path / "result.npz"
    coordinator = subprocess.Popen(coordinator_argv(scenario, endpoint, result_path))
    agents = {a: subprocess.Popen(agent_argv(scenario, a, starts[a], endpoint)) for a in starts}
    restarted: subprocess.Popen[bytes] | None = None
    mapped: list[MapDelta] = []
    try:
        with Bus(BusConfig(mode="client", connect=(endpoint,))) as observer:
            inbox = Inbox()
            observer.subscribe("tandem/mavkill/coord/status", inbox, "status")
            observer.subscribe("tandem/mavkill/agent/mav1/report", inbox, "report")
            observer.subscribe("tandem/mavkill/agent/mav1/map", inbox, "map")
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                env = inbox.get(1.0)
                if env is not None and env.tag == "map":
                    mapped.append(codec.decode(env.payload, MapDelta))
                if (
                    env is not None
                    and env.tag == "report"
                    and codec.decode(env.payload, Report).iteration >= 2
                ):
                    break
            else:
                pytest.fail("mav1 never reported iteration 2")
            os.kill(agents["ugv1"].pid, signal.SIGKILL)
            killed_at = time.monotonic()
            while time.monotonic() < killed_at + 12:  # past the lease: the UGV is gone
                env = inbox.get(0.5)
                if env is not None and env.tag == "map":
                    mapped.append(codec.decode(env.payload, MapDelta))
                if env is not None and env.tag == "status":
                    status = codec.decode(env.payload, CoordStatus)
                    assert not (status.state == "running" and status.agents == ("mav1",))
            restarted = subprocess.Popen(agent_argv(scenario, "ugv1", starts["ugv1"], endpoint))
            assert coordinator.wait(timeout=180) == 0
    finally:
        for proc in [coordinator, *agents.values(), *([restarted] if restarted else [])]:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    result = load_result(result_path)
    assert result.completed and result.agents["ugv1"].drops >= 1
    assert result.elevated_cells is not None and mapped
    flat = result.elevated_cells.reshape(-1)
    for delta in mapped:
        assert bool(np.all(flat[delta.indices] >= delta.values))


@pytest.mark.timeout(240)
def test_a_paused_mav_is_waited_for_while_the_elevated_layer_is_unfinished(
    tmp_path: Path,
) -> None:
    """SIGSTOP the MAV of a 1 UGV + 1 MAV process fleet: it is dropped after its lease and
    the UGV finishes the floor alone, but the coordinator does not call the run completed
    with desks unmapped (it did: elevated coverage 0.12); it waits, the MAV resumes and
    rejoins, and the run completes with everything the MAV mapped in the final map."""
    scenario = ExploreScenario(world="office_desks", ugvs=1, mavs=1, seed=0, fleet="mavstop")
    world = scenario_world(scenario)
    starts = agent_starts(scenario, world.ugv_occupancy())
    endpoint = free_loopback_endpoint()
    result_path = tmp_path / "result.npz"
    coordinator = subprocess.Popen(coordinator_argv(scenario, endpoint, result_path))
    agents = {a: subprocess.Popen(agent_argv(scenario, a, starts[a], endpoint)) for a in starts}
    mapped: list[MapDelta] = []
    try:
        with Bus(BusConfig(mode="client", connect=(endpoint,))) as observer:
            inbox = Inbox()
            observer.subscribe("tandem/mavstop/agent/mav1/report", inbox, "report")
            observer.subscribe("tandem/mavstop/agent/mav1/map", inbox, "map")
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                env = inbox.get(1.0)
                if env is not None and env.tag == "map":
                    mapped.append(codec.decode(env.payload, MapDelta))
                if (
                    env is not None
                    and env.tag == "report"
                    and codec.decode(env.payload, Report).iteration >= 2
                ):
                    break
            else:
                pytest.fail("mav1 never reported iteration 2")
            time.sleep(0.5)
            mapped.extend(
                codec.decode(e.payload, MapDelta) for e in inbox.drain() if e.tag == "map"
            )
            os.kill(agents["mav1"].pid, signal.SIGSTOP)
            time.sleep(25)  # the UGV alone finishes the floor within this (about 12 s)
            assert coordinator.poll() is None, "the run ended with the MAV away"
            os.kill(agents["mav1"].pid, signal.SIGCONT)
            assert coordinator.wait(timeout=180) == 0
    finally:
        for proc in [coordinator, *agents.values()]:
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGCONT)
                proc.kill()
            proc.wait()
    result = load_result(result_path)
    assert result.completed and result.agents["mav1"].drops >= 1
    assert result.elevated_cells is not None and mapped
    flat = result.elevated_cells.reshape(-1)
    for delta in mapped:
        assert bool(np.all(flat[delta.indices] >= delta.values))
