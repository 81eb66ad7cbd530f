"""Deployed fleets recover: a killed coordinator or router, a hung agent, each as its own
process, and the run still completes with nothing mapped lost (issue 8, findings 17-19)."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from coordinator.services.result_io import load_result
from coordinator.services.summary import build_summary
from protocol import codec
from protocol.bus import Bus, Inbox
from protocol.bus_config import BusConfig
from protocol.messages import CoordStatus, MapDelta, Report
from sims.endpoints import free_loopback_endpoint
from sims.fleet_commands import agent_argv, coordinator_argv
from sims.scenario import ExploreScenario
from sims.starts import resolve_starts
from sims.worlds import load_world
from tests.sims.small_world import write_two_rooms

#: 2 UGVs: 55 iterations of ~0.1 s, so that the other agent does not finish during a hang.
SCENARIO = ExploreScenario(world="room_with_corner", ugvs=2, seed=2)


def _small(folder: Path) -> ExploreScenario:
    """Two small rooms, a short laser and short steps: 17 iterations."""
    world = str(write_two_rooms(folder))
    return ExploreScenario(
        world=world, ugvs=2, starts=((1.0, 1.5), (1.0, 2.2)), laser_range_m=1.5, horizon_m=0.5
    )


def _as_client(argv: list[str], endpoint: str) -> list[str]:
    """Replace the launcher's own -m/-e/-l flags by a client connected to ``endpoint``."""
    last_mode_flag = len(argv) - 1 - argv[::-1].index("-m")  # not python's own "-m"
    return [*argv[:last_mode_flag], "-m", "client", "-e", endpoint]


@dataclass
class _Fleet:
    """A coordinator, its agents and maybe a router, each a process logging to a file."""

    folder: Path
    scenario: ExploreScenario
    via_router: bool
    endpoint: str = field(default_factory=free_loopback_endpoint)
    procs: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)

    @property
    def result_path(self) -> Path:
        return self.folder / "result.npz"

    def log(self, name: str) -> str:
        return (self.folder / f"{name}.log").read_text()

    def start(self, name: str, argv: list[str]) -> subprocess.Popen[bytes]:
        with (self.folder / f"{name}.log").open("ab") as log:
            proc = subprocess.Popen(argv, stderr=log)
        self.procs[name] = proc
        return proc

    def start_router(self) -> None:
        self.start("router", [sys.executable, "-m", "cli.router", "-l", self.endpoint])

    def start_coordinator(self) -> subprocess.Popen[bytes]:
        argv = coordinator_argv(self.scenario, self.endpoint, self.result_path)
        return self.start(
            "coordinator", _as_client(argv, self.endpoint) if self.via_router else argv
        )

    def start_agents(self) -> None:
        starts = resolve_starts(self.scenario, load_world(self.scenario.world))
        for agent, start in zip(self.scenario.agent_ids, starts, strict=True):
            argv = agent_argv(self.scenario, agent, start, self.endpoint)
            self.start(agent, _as_client(argv, self.endpoint))

    def kill(self, name: str) -> None:
        os.kill(self.procs[name].pid, signal.SIGKILL)
        self.procs[name].wait()

    def finish(self, timeout_s: float = 60) -> None:
        """The coordinator completes (exit 0), then every agent leaves with exit 0."""
        assert self.procs["coordinator"].wait(timeout=timeout_s) == 0, self.log("coordinator")
        for agent in self.scenario.agent_ids:
            assert self.procs[agent].wait(timeout=15) == 0, self.log(agent)

    def close(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.kill()
            proc.wait()


@contextmanager
def _fleet(
    tmp_path: Path, fleet: str, *, via_router: bool, scenario: ExploreScenario = SCENARIO
) -> Iterator[_Fleet]:
    running = _Fleet(tmp_path, dataclasses.replace(scenario, fleet=fleet), via_router)
    try:
        if via_router:
            running.start_router()
        running.start_coordinator()
        running.start_agents()
        yield running
    finally:
        running.close()


def _record_until(
    inbox: Inbox, iteration: int, deltas: list[MapDelta], reports: dict[str, Report] | None = None
) -> None:
    """Collect agents' map deltas (and their last reports) until a report of ``iteration``
    (deadline 60 s)."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        env = inbox.get(0.5)
        if env is None:
            continue
        if env.tag == "map":
            deltas.append(codec.decode(env.payload, MapDelta))
        elif env.tag == "report":
            report = codec.decode(env.payload, Report)
            if reports is not None:
                reports[report.agent_id] = report
            if report.iteration >= iteration:
                return
    pytest.fail(f"no agent reported iteration {iteration}")


def _observe(bus: Bus, fleet: str) -> Inbox:
    inbox = Inbox()
    bus.subscribe(f"tandem/{fleet}/agent/*/map", inbox, "map")
    bus.subscribe(f"tandem/{fleet}/agent/*/report", inbox, "report")
    bus.subscribe(f"tandem/{fleet}/coord/status", inbox, "status")
    return inbox


def _holds(cells: np.ndarray, deltas: list[MapDelta]) -> bool:
    flat = cells.reshape(-1)
    return all(bool(np.all(flat[d.indices] >= d.values)) for d in deltas)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("via_router", [False, True], ids=["coordinator-router", "tandem-router"])
def test_a_killed_coordinator_restarted_completes_the_run(tmp_path: Path, via_router: bool) -> None:
    """kill -9 of the coordinator mid-run: the agents notice (once), hold and wait; the same
    command restarted rebuilds the map from their snapshots, continues the iteration count
    and completes, with every cell published before the kill in the final map; each agent's
    record starts at its true start, and its path and distance hold the driving before."""
    published: list[MapDelta] = []
    before: dict[str, Report] = {}
    with _fleet(tmp_path, "coordkill", via_router=via_router, scenario=_small(tmp_path)) as fleet:
        with Bus(BusConfig(mode="client", connect=(fleet.endpoint,))) as observer:
            inbox = _observe(observer, "coordkill")
            _record_until(inbox, 3, published, before)
            fleet.kill("coordinator")
            published += [
                codec.decode(e.payload, MapDelta) for e in inbox.drain() if e.tag == "map"
            ]
        fleet.start_coordinator()
        fleet.finish()
        logs = [fleet.log(a) for a in fleet.scenario.agent_ids]
        coordinator_log = fleet.log("coordinator")
    assert all(log.count("lost the coordinator") == 1 for log in logs), logs
    assert all("a coordinator is back" in log for log in logs), logs
    assert "continuing the run after it" in coordinator_log
    result = load_result(fleet.result_path)
    assert result.completed and result.first_iteration >= 4
    assert result.iterations > result.first_iteration
    assert published and _holds(result.cells, published)
    starts = dict(zip(fleet.scenario.agent_ids, fleet.scenario.starts, strict=True))
    summary = build_summary(result, None, world="two_rooms", seed=None, allocator="ip")
    for entry in summary["agents"]:
        record, start = result.agents[entry["id"]], starts[entry["id"]]
        assert entry["start_xy"] == pytest.approx(start, abs=1e-6)
        path = np.concatenate(record.path)
        assert tuple(path[0]) == pytest.approx(start, abs=1e-6)
        # The path holds the drive before the kill: where the agent stood at its last report.
        drove_to = np.array([before[entry["id"]].x_m, before[entry["id"]].y_m], np.float32)
        assert float(np.hypot(*(path - drove_to).T).min()) < 1e-3
        assert entry["distance_m"] > before[entry["id"]].total_distance_m


@pytest.mark.timeout(120)
def test_a_router_restart_is_a_partition_both_sides_wait_out(tmp_path: Path) -> None:
    """kill -9 of the router between coordinator and agents, restarted 3 s later: the
    coordinator waits for the agents instead of stopping, they come back and resync, and
    the run completes with every cell published before the kill in the final map."""
    published: list[MapDelta] = []
    with _fleet(tmp_path, "routerkill", via_router=True, scenario=_small(tmp_path)) as fleet:
        with Bus(BusConfig(mode="client", connect=(fleet.endpoint,))) as observer:
            inbox = _observe(observer, "routerkill")
            _record_until(inbox, 3, published)
            fleet.kill("router")
            published += [
                codec.decode(e.payload, MapDelta) for e in inbox.drain() if e.tag == "map"
            ]
        time.sleep(3.0)  # the fault under test: the router is down for 3 s
        fleet.start_router()
        fleet.finish()
        coordinator_log = fleet.log("coordinator")
    assert "no live agent: waiting up to 30 s" in coordinator_log
    assert "back after" in coordinator_log
    result = load_result(fleet.result_path)
    assert result.completed and set(result.agents) == set(fleet.scenario.agent_ids)
    assert _holds(result.cells, published)


@pytest.mark.timeout(120)
def test_a_hung_agent_that_returns_gets_work_and_its_driving_counts(tmp_path: Path) -> None:
    """SIGSTOP of an agent past its 2 s lease, then SIGCONT: it is dropped, comes back, is
    planned for again (reports later iterations), and the run's distance for it is all it
    drove (its last report's odometry)."""
    last: dict[str, Report] = {}
    # Short drives (~280 iterations, ~9 s): the run must outlast the 3 s freeze with work left
    # for the agent that returns (at 5 m drives one UGV alone finishes it in about 2 s).
    slow = dataclasses.replace(SCENARIO, horizon_m=0.5)
    with _fleet(tmp_path, "hang", via_router=False, scenario=slow) as fleet:
        with Bus(BusConfig(mode="client", connect=(fleet.endpoint,))) as observer:
            inbox = _observe(observer, "hang")
            _record_until(inbox, 2, [])
            hung = fleet.procs["ugv2"]
            os.kill(hung.pid, signal.SIGSTOP)
            frozen_at = time.monotonic()
            dropped = False
            while time.monotonic() < frozen_at + 3.0:  # the fault: 3 s frozen, lease 2 s
                env = inbox.get(0.1)
                if env is not None and env.tag == "status":
                    status = codec.decode(env.payload, CoordStatus)
                    dropped |= status.state == "running" and "ugv2" not in status.agents
            os.kill(hung.pid, signal.SIGCONT)
            assert dropped, "the coordinator never dropped the frozen agent"
            resumed_at, back_at, stopped_at = time.monotonic(), None, None
            while fleet.procs["coordinator"].poll() is None:
                env = inbox.get(0.2)
                if env is None:
                    continue
                if env.tag == "report":
                    report = codec.decode(env.payload, Report)
                    last[report.agent_id] = report
                if env.tag == "status":
                    status = codec.decode(env.payload, CoordStatus)
                    if back_at is None and "ugv2" in status.agents:
                        back_at, stopped_at = time.monotonic(), status.iteration
        fleet.finish()
        coordinator_log = fleet.log("coordinator")
    assert "agent ugv2 left" in coordinator_log
    assert "agent ugv2 is reachable again (it had left 1 time(s))" in coordinator_log
    assert back_at is not None and stopped_at is not None, "the agent was never planned for again"
    assert back_at - resumed_at < 10.0
    assert last["ugv2"].iteration > stopped_at
    result = load_result(fleet.result_path)
    assert result.completed and result.agents["ugv2"].drops >= 1
    assert result.agents["ugv2"].distance_m == pytest.approx(last["ugv2"].total_distance_m)
