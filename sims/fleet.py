"""Running an exploration scenario: all sessions in one process, or one process each.

In one process the coordinator opens a router session on a loopback port and every agent a
client session connected to it, each agent on its own thread. With ``processes=True`` the
same scenario runs as ``tandem-coordinator`` plus one ``tandem-agent`` per vehicle, started
with ``subprocess`` (never ``fork`` after a session is open). Both give the same
``iterations`` and ``total_distance_m`` for a seed: sync iterations make the run
independent of timing.

A scenario's world, starts and vehicles are :mod:`sims.scenario` and :mod:`sims.starts`; the
processes' command lines are :mod:`sims.fleet_commands`. MAVs start where the UGV they follow
starts; UGVs drive and scan :meth:`~sims.elevated_world.ElevatedWorld.ugv_occupancy` (desks
block them) and MAVs fly above the desks.
"""

from __future__ import annotations

import contextlib
import logging
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

from agents.base import AgentConfig
from agents.explorer import ExplorerAgent
from coordinator.allocation import make_allocator
from coordinator.exploration import ExplorationConfig
from coordinator.services.exploration import (
    CoordinatorConfig,
    ExplorationCoordinator,
    IterationInfo,
    RunResult,
)
from coordinator.services.result_io import load_result
from coordinator.services.settings import config_toml
from coordinator.team_config import TeamConfig
from coordinator.teams import TeamFormationConfig
from protocol import keys
from protocol.bus import Bus
from protocol.bus_config import BusConfig
from sims.endpoints import free_loopback_endpoint
from sims.fleet_comm import FleetComm, drop_counts
from sims.fleet_commands import agent_argv, coordinator_argv
from sims.fleet_errors import FleetError, FleetStoppedError
from sims.run_world import is_world_file_path, write_run_world
from sims.scenario import ExploreScenario, scenario_world
from sims.simulated import simulated_explorer, simulated_mav
from sims.starts import agent_starts

__all__ = ["AGENT_LEASE_S", "run_in_process", "run_processes"]

log = logging.getLogger(__name__)

#: Agents' link lease (DESIGN.md "Presence": short, 1-3 s).
AGENT_LEASE_S = 2.0
#: How long an in-process fleet waits for an announced map delta (or broadcast) before it
#: resyncs: every session is on loopback, so a delta is late by milliseconds or lost (the
#: comm model dropped it), and each loss cost the 2 s deployed default (a lossy 4-UGV team
#: run on loop_with_corridor spent 10 of its 21 s in such waits).
IN_PROCESS_MAP_WAIT_S = 0.5


def _team_config(scenario: ExploreScenario) -> TeamConfig:
    """What the coordinator's UGV+MAV planning must know of the scenario's vehicles."""
    return TeamConfig(
        mav_radius_m=scenario.mav_radius_m,
        ugv_sensor_range_m=scenario.laser_range_m,
        ugv_horizon_m=scenario.horizon_m,
    )


def _coordinator_config(scenario: ExploreScenario) -> CoordinatorConfig:
    return CoordinatorConfig(
        fleet=scenario.fleet,
        expected_agents=scenario.ugvs + scenario.mavs,
        max_iterations=scenario.max_iterations,
        exploration=ExplorationConfig(robot_radius_m=scenario.robot_radius_m),
        team=_team_config(scenario),
        epoch=1,
        teams=scenario.team_formation,
        report_timeout_s=scenario.report_timeout_s,
        map_wait_s=IN_PROCESS_MAP_WAIT_S,
    )


def _write_team_toml(team: TeamConfig, teams: TeamFormationConfig, path: Path) -> None:
    """A ``tandem-coordinator --config`` file holding the fleet's ``[team]`` settings and its
    team formation (``[teams]``, team mode: Dewan et al. 2013 §IV)."""
    tables: dict[str, object] = {"team": team}
    if teams != TeamFormationConfig():
        tables["teams"] = teams
    path.write_text(config_toml(tables), encoding="utf-8")


def run_in_process(
    scenario: ExploreScenario,
    *,
    progress: Callable[[IterationInfo], None] | None = None,
    endpoint: str | None = None,
    stop: threading.Event | None = None,
    vehicles: dict[str, ExplorerAgent] | None = None,
    watch: Callable[[Bus], contextlib.AbstractContextManager[object]] | None = None,
) -> RunResult:
    """Run the scenario with a router and N client sessions in this process.

    The scenario's communication model (``comm``) applies to everything each vehicle and
    the coordinator receive (:class:`~sims.fleet_comm.FleetComm`); the result's
    ``messages_dropped`` counts what it dropped.

    Args:
        scenario: what to run.
        progress: called after every iteration (on the coordinator's thread).
        endpoint: where the router listens (default: a free loopback port).
        stop: set it (from a signal handler, say) to end the run after the current
            iteration; the result then holds everything mapped so far.
        vehicles: if given, filled with every vehicle's agent object (agent id -> agent),
            e.g. to compare what each one sensed with the merged map.
        watch: entered with the router's own session (not the comm model's view of it)
            before the coordinator and any vehicle start, left after the last vehicle
            stopped: a bus recorder there sees every message of the run, from the first.
    """
    world = scenario_world(scenario)
    truth = world.ugv_occupancy()
    starts = agent_starts(scenario, truth)
    endpoint = endpoint or free_loopback_endpoint()
    spec = scenario.vehicle_spec
    mavs = set(scenario.mav_ids)
    errors: list[BaseException] = []
    stop = stop if stop is not None else threading.Event()
    comm = FleetComm(scenario, world, starts)

    def agent_main(agent_id: str, start: tuple[float, float]) -> None:
        try:
            config = AgentConfig(
                agent_id=agent_id,
                kind="mav" if agent_id in mavs else "ugv",
                fleet=scenario.fleet,
                horizon_m=scenario.horizon_m,
                sense_step_m=scenario.sense_step_m,
                epoch=1,
                map_wait_s=IN_PROCESS_MAP_WAIT_S,
            )
            bus_config = BusConfig(
                mode="client", connect=(endpoint,), shared_memory=False, lease_s=AGENT_LEASE_S
            )
            with Bus(bus_config) as session:
                bus = comm.wrap(session, agent_id)
                if agent_id in mavs:
                    agent: ExplorerAgent = simulated_mav(
                        bus, config, world, start, scenario.mav_spec
                    )
                else:
                    agent = simulated_explorer(bus, config, truth, start, spec)
                if vehicles is not None:
                    vehicles[agent_id] = agent
                agent.run(stop)
        except BaseException as exc:  # reported by the caller, never lost in a thread
            errors.append(exc)
            stop.set()

    with (
        Bus(BusConfig(mode="router", listen=(endpoint,), shared_memory=False)) as session,
        watch(session) if watch is not None else contextlib.nullcontext(),
    ):
        coordinator = ExplorationCoordinator(
            comm.wrap(session, keys.COORD_ID),
            _coordinator_config(scenario),
            truth.geometry,
            make_allocator(scenario.allocator),
            progress=progress,
            on_teams=comm.set_teams if comm.team_mode else None,
        )
        threads = [
            threading.Thread(target=agent_main, args=(a, s), name=a, daemon=True)
            for a, s in starts.items()
        ]
        for thread in threads:
            thread.start()
        try:
            result = coordinator.run(stop)
        finally:
            stop.set()
            for thread in threads:
                thread.join(timeout=10)
            comm.close()
    result.messages_dropped = comm.dropped()
    hung = [t.name for t in threads if t.is_alive()]
    if hung:
        raise FleetError(f"agent thread(s) {hung} did not stop within 10 s of the run's end")
    if errors:
        raise FleetError(f"an agent failed: {errors[0]!r}") from errors[0]
    return result


def run_processes(
    scenario: ExploreScenario, *, timeout_s: float = 600.0, stop: threading.Event | None = None
) -> RunResult:
    """Run the scenario as one coordinator process plus one process per vehicle.

    ``stop`` (set by a signal handler, say) sends SIGTERM to every process: the coordinator
    ends the run after the current iteration and writes what it has, the agents leave.
    """
    if not scenario.comm_spec.ideal:
        raise FleetError(
            "the comm model (dropouts by range, walls, loss) is simulated in one process: drop "
            f"--processes (comm {scenario.comm!r}), or put real faults between processes "
            "(docs/netns.md)"
        )
    world = scenario_world(scenario)
    starts = agent_starts(scenario, world.ugv_occupancy())
    endpoint = free_loopback_endpoint()
    with tempfile.TemporaryDirectory(prefix="tandem-run-") as tmp:
        result_path = Path(tmp) / "result.npz"
        agents_world: str | None = None
        coordinator_world: str | None = None
        if scenario.furnish or is_world_file_path(scenario.world):
            # A world only this process built (or one the coordinator's map reader does not
            # take): every process loads the very same grids from the run's folder.
            files = write_run_world(world, Path(tmp) / "world")
            agents_world, coordinator_world = str(files.world), str(files.ugv_map)
        config: Path | None = None
        team, teams = _team_config(scenario), scenario.team_formation
        if team != TeamConfig() or teams != TeamFormationConfig():
            # What the in-process coordinator is given, for the same plans in both modes.
            config = Path(tmp) / "coordinator.toml"
            _write_team_toml(team, teams, config)
        argv = coordinator_argv(
            scenario, endpoint, result_path, world=coordinator_world, config=config
        )
        procs = [subprocess.Popen(argv)]
        procs += [
            subprocess.Popen(agent_argv(scenario, a, s, endpoint, world=agents_world))
            for a, s in starts.items()
        ]
        try:
            code = _wait_for(procs[0], timeout_s, stop, procs)
            for proc in procs[1:]:
                proc.wait(timeout=15)
        except subprocess.TimeoutExpired as exc:
            raise FleetError(f"the run did not finish within {timeout_s} s") from exc
        finally:
            for proc in procs:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
        if not result_path.exists():
            if stop is not None and stop.is_set():
                raise FleetStoppedError("stopped before the coordinator had a result to write")
            raise FleetError(f"the coordinator exited with {code} and wrote no result")
        result = load_result(result_path)
    # The comm model is ideal here (else refused above): it dropped nothing, as in one process.
    result.messages_dropped = drop_counts([])
    return result


def _wait_for(
    proc: subprocess.Popen[bytes],
    timeout_s: float,
    stop: threading.Event | None,
    everyone: list[subprocess.Popen[bytes]],
) -> int:
    """Wait for ``proc``; on ``stop``, SIGTERM every process at once and keep waiting.

    Until ``stop`` is set the wait is on ``stop`` itself, so the signal goes to every
    process the moment it is set, not at the next poll of ``proc``.
    """
    deadline = time.monotonic() + timeout_s
    signalled = False
    while True:
        if stop is not None and not signalled:
            if stop.wait(0.1):
                signalled = True
                for other in everyone:
                    if other.poll() is None:
                        other.terminate()
            code = proc.poll()
            if code is not None:
                return code
        else:
            try:
                return proc.wait(timeout=0.1)
            except subprocess.TimeoutExpired:
                pass
        if time.monotonic() > deadline:
            raise subprocess.TimeoutExpired(proc.args, timeout_s)
