"""Running an exploration scenario: all sessions in one process, or one process each.

In one process the coordinator opens a router session on a loopback port and every agent a
client session connected to it, each agent on its own thread. With ``processes=True`` the
same scenario runs as ``tandem-coordinator`` plus one ``tandem-agent`` per vehicle, started
with ``subprocess`` (never ``fork`` after a session is open). Both give the same
``iterations`` and ``total_distance_m`` for a seed: sync iterations make the run
independent of timing.

A scenario with ``mavs`` > 0 adds MAVs ``mav1..mavM`` (Dewan et al. 2013: UGVs map the floor,
MAVs the surfaces above desks and tables). MAV i starts where UGV ((i - 1) mod N) + 1 starts
and is paired with it (it follows that UGV while passive); the world is
:func:`scenario_world` (any map or world file, furnished with ``furnish`` desks), in which
UGVs drive and scan :meth:`~sims.elevated_world.ElevatedWorld.ugv_occupancy` (desks block
them) and MAVs fly above the desks.
"""

from __future__ import annotations

import logging
import math
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agents.base import AgentConfig
from coordinator.allocation import make_allocator
from coordinator.exploration import ExplorationConfig
from coordinator.services.exploration import (
    CoordinatorConfig,
    ExplorationCoordinator,
    IterationInfo,
    RunResult,
)
from coordinator.services.result_io import load_result
from coordinator.team_config import TeamConfig
from gridmap.occupancy import OccupancyMap
from gridmap.planning import traversable
from protocol.bus import Bus, BusConfig
from protocol.config import load_config
from sims.elevated_world import ElevatedWorld
from sims.endpoints import free_loopback_endpoint
from sims.errors import SimError
from sims.run_world import build_world, is_world_file_path, write_run_world
from sims.simulated import DEFAULT_ALTITUDE_M, SimVehicleSpec, simulated_explorer, simulated_mav

log = logging.getLogger(__name__)

#: Agents' link lease (DESIGN.md "Presence": short, 1-3 s).
AGENT_LEASE_S = 2.0


class FleetError(SimError):
    """A fleet run could not start or did not finish."""


class FleetStoppedError(FleetError):
    """The run was stopped (by a signal, say) before the coordinator had a result to give."""


@dataclass(frozen=True, slots=True, kw_only=True)
class ExploreScenario:
    """One exploration run: the world, the fleet and every parameter that shapes it.

    ``world`` is a built-in world (floor-only or with an elevated layer), a map YAML or a
    world file; ``furnish`` desks are added to it (:func:`scenario_world`). ``mavs`` MAVs fly
    at ``mav_altitude_m`` with radius ``mav_radius_m`` at the UGVs' speed.
    """

    world: str
    ugvs: int = 3
    mavs: int = 0
    furnish: int = 0
    mav_altitude_m: float = DEFAULT_ALTITUDE_M
    mav_radius_m: float = 0.15
    allocator: str = "nearest"
    seed: int = 0
    max_iterations: int = 1000
    robot_radius_m: float = 0.2
    speed_mps: float = 0.5
    laser_range_m: float = 8.0
    laser_resolution_deg: float = 1.0
    horizon_m: float = 5.0
    sense_step_m: float = 0.5
    fleet: str = "sim"
    starts: tuple[tuple[float, float], ...] = field(default=())

    def __post_init__(self) -> None:
        if self.mavs < 0:
            raise FleetError(f"mavs must be >= 0, got {self.mavs}")
        if self.ugvs < 1:
            if self.mavs:
                raise FleetError(
                    f"{self.mavs} MAV(s) need at least one UGV to follow: give ugvs >= 1, got "
                    f"{self.ugvs}"
                )
            raise FleetError(f"ugvs must be >= 1, got {self.ugvs}")
        if self.furnish < 0:
            raise FleetError(f"furnish must be >= 0 (desks to place), got {self.furnish}")
        if self.starts and len(self.starts) != self.ugvs:
            raise FleetError(f"give {self.ugvs} starts, got {len(self.starts)}")
        if self.seed < 0:
            raise FleetError(f"seed must be >= 0 (numpy seeds are non-negative), got {self.seed}")
        _ = self.vehicle_spec  # validates speed, radius and laser (SimError)
        _ = self.mav_spec  # validates the MAVs' radius and altitude (SimError)
        for name in ("horizon_m", "sense_step_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise FleetError(f"{name} must be a finite number > 0, got {value}")

    @classmethod
    def from_file(cls, path: str | Path) -> ExploreScenario:
        """Load from a TOML file of field names (missing keys keep their defaults)."""
        return load_config(cls, path)

    @property
    def vehicle_spec(self) -> SimVehicleSpec:
        """Speed, radius and laser of every vehicle of the scenario."""
        return SimVehicleSpec(
            speed_mps=self.speed_mps,
            robot_radius_m=self.robot_radius_m,
            laser_range_m=self.laser_range_m,
            laser_resolution_deg=self.laser_resolution_deg,
        )

    @property
    def mav_spec(self) -> SimVehicleSpec:
        """Speed, radius and altitude of every MAV of the scenario."""
        return SimVehicleSpec(
            speed_mps=self.speed_mps,
            robot_radius_m=self.mav_radius_m,
            altitude_m=self.mav_altitude_m,
        )

    @property
    def ugv_ids(self) -> list[str]:
        """The UGVs' ids: ugv1..ugvN."""
        return [f"ugv{i + 1}" for i in range(self.ugvs)]

    @property
    def mav_ids(self) -> list[str]:
        """The MAVs' ids: mav1..mavM."""
        return [f"mav{i + 1}" for i in range(self.mavs)]

    @property
    def agent_ids(self) -> list[str]:
        """The vehicles' ids: the UGVs, then the MAVs."""
        return self.ugv_ids + self.mav_ids

    @property
    def mav_pairs(self) -> dict[str, str]:
        """The UGV each MAV starts at and follows: MAV i with UGV ((i - 1) mod N) + 1."""
        return {f"mav{i + 1}": f"ugv{i % self.ugvs + 1}" for i in range(self.mavs)}


def scenario_world(scenario: ExploreScenario) -> ElevatedWorld:
    """The world of the scenario: its map or world file with ``furnish`` more desks, placed
    with ``numpy.random.default_rng(scenario.seed)`` and keeping corridors open for its UGVs
    (a floor-only map without furniture is a world without elevated regions).

    Raises:
        MapError: an unknown world or a bad map or world file.
        FurnishError: the desks do not fit.
    """
    return build_world(
        scenario.world,
        furnish_n=scenario.furnish,
        seed=scenario.seed,
        ugv_radius_m=scenario.robot_radius_m,
    )


def choose_starts(
    truth: OccupancyMap, count: int, *, radius_m: float, rng: np.random.Generator
) -> list[tuple[float, float]]:
    """Start points: a random open cell, then the others packed around it ~0.6 m apart.

    Only cells at least 2 robot radii from walls are used, so every robot can move.
    """
    open_cells = traversable(np.asarray(truth.cells), truth.geometry, 2 * radius_m)
    candidates = np.argwhere(open_cells)  # (iy, ix)
    if candidates.shape[0] == 0:
        raise FleetError("the world has no free cell far enough from walls to start on")
    geo = truth.geometry
    first = candidates[rng.integers(candidates.shape[0])]
    centre = np.array(geo.cell_to_world(int(first[1]), int(first[0])))
    xy = (
        geo.origin_x_m + (candidates[:, 1] + 0.5) * geo.resolution_m,
        geo.origin_y_m + (candidates[:, 0] + 0.5) * geo.resolution_m,
    )
    points = np.stack(xy, axis=1)
    order = np.argsort(np.linalg.norm(points - centre, axis=1), kind="stable")
    chosen: list[tuple[float, float]] = []
    for i in order:
        p = (float(points[i, 0]), float(points[i, 1]))
        if all(math.dist(p, q) >= 0.6 for q in chosen):
            chosen.append(p)
            if len(chosen) == count:
                return chosen
    raise FleetError(f"no room for {count} robots around the start point")


def resolve_starts(scenario: ExploreScenario, truth: OccupancyMap) -> list[tuple[float, float]]:
    """The scenario's starts, or seeded ones."""
    if scenario.starts:
        for x, y in scenario.starts:
            if not truth.is_free(x, y):
                raise FleetError(f"start ({x}, {y}) is not on a free cell")
        return list(scenario.starts)
    rng = np.random.default_rng(scenario.seed)
    return choose_starts(truth, scenario.ugvs, radius_m=scenario.robot_radius_m, rng=rng)


def agent_starts(scenario: ExploreScenario, truth: OccupancyMap) -> dict[str, tuple[float, float]]:
    """Every vehicle's start, UGVs then MAVs: a MAV starts where the UGV it follows does
    (``truth`` is the UGVs' floor, :func:`scenario_world` (...).ugv_occupancy())."""
    starts = dict(zip(scenario.ugv_ids, resolve_starts(scenario, truth), strict=True))
    for mav, ugv in scenario.mav_pairs.items():
        starts[mav] = starts[ugv]
    return starts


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
    )


def _write_team_toml(team: TeamConfig, path: Path) -> None:
    """A ``tandem-coordinator --config`` file holding the ``[team]`` fields the fleet sets."""
    lines = ["[team]"] + [
        f"{name} = {getattr(team, name)!r}"
        for name in ("mav_radius_m", "ugv_sensor_range_m", "ugv_horizon_m")
    ]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def run_in_process(
    scenario: ExploreScenario,
    *,
    progress: Callable[[IterationInfo], None] | None = None,
    endpoint: str | None = None,
    stop: threading.Event | None = None,
) -> RunResult:
    """Run the scenario with a router and N client sessions in this process.

    Args:
        scenario: what to run.
        progress: called after every iteration (on the coordinator's thread).
        endpoint: where the router listens (default: a free loopback port).
        stop: set it (from a signal handler, say) to end the run after the current
            iteration; the result then holds everything mapped so far.
    """
    world = scenario_world(scenario)
    truth = world.ugv_occupancy()
    starts = agent_starts(scenario, truth)
    endpoint = endpoint or free_loopback_endpoint()
    spec = scenario.vehicle_spec
    mavs = set(scenario.mav_ids)
    errors: list[BaseException] = []
    stop = stop if stop is not None else threading.Event()

    def agent_main(agent_id: str, start: tuple[float, float]) -> None:
        try:
            config = AgentConfig(
                agent_id=agent_id,
                kind="mav" if agent_id in mavs else "ugv",
                fleet=scenario.fleet,
                horizon_m=scenario.horizon_m,
                sense_step_m=scenario.sense_step_m,
                epoch=1,
            )
            bus_config = BusConfig(
                mode="client", connect=(endpoint,), shared_memory=False, lease_s=AGENT_LEASE_S
            )
            with Bus(bus_config) as bus:
                if agent_id in mavs:
                    simulated_mav(bus, config, world, start, scenario.mav_spec).run(stop)
                else:
                    simulated_explorer(bus, config, truth, start, spec).run(stop)
        except BaseException as exc:  # reported by the caller, never lost in a thread
            errors.append(exc)
            stop.set()

    with Bus(BusConfig(mode="router", listen=(endpoint,), shared_memory=False)) as bus:
        coordinator = ExplorationCoordinator(
            bus,
            _coordinator_config(scenario),
            truth.geometry,
            make_allocator(scenario.allocator),
            progress=progress,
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
    hung = [t.name for t in threads if t.is_alive()]
    if hung:
        raise FleetError(f"agent thread(s) {hung} did not stop within 10 s of the run's end")
    if errors:
        raise FleetError(f"an agent failed: {errors[0]!r}") from errors[0]
    return result


def agent_argv(
    scenario: ExploreScenario,
    agent_id: str,
    start: tuple[float, float],
    endpoint: str,
    *,
    world: str | None = None,
) -> list[str]:
    """The ``tandem-agent`` command line for one vehicle of the scenario (a MAV if
    ``agent_id`` is one of :attr:`ExploreScenario.mav_ids`); ``world`` replaces the
    scenario's (e.g. the furnished world written by :func:`write_run_world`)."""
    mav = agent_id in scenario.mav_ids
    if mav:
        vehicle = [
            "--robot-radius-m",
            repr(scenario.mav_radius_m),
            "--altitude-m",
            repr(scenario.mav_altitude_m),
        ]
    else:
        vehicle = [
            "--robot-radius-m",
            repr(scenario.robot_radius_m),
            "--laser-range-m",
            repr(scenario.laser_range_m),
            "--laser-resolution-deg",
            repr(scenario.laser_resolution_deg),
        ]
    return [
        sys.executable,
        "-m",
        "cli.agent",
        "--id",
        agent_id,
        "--kind",
        "mav" if mav else "ugv",
        "--fleet",
        scenario.fleet,
        "--world",
        scenario.world if world is None else world,
        # One word with "=": a negative X would otherwise read as an option.
        f"--start={start[0]!r},{start[1]!r}",
        "--speed-mps",
        repr(scenario.speed_mps),
        *vehicle,
        "--horizon-m",
        repr(scenario.horizon_m),
        "--sense-step-m",
        repr(scenario.sense_step_m),
        "-m",
        "client",
        "-e",
        endpoint,
    ]


def coordinator_argv(
    scenario: ExploreScenario,
    endpoint: str,
    result_path: Path,
    *,
    world: str | None = None,
    config: Path | None = None,
) -> list[str]:
    """The ``tandem-coordinator`` command line for the scenario; ``world`` replaces the
    scenario's (e.g. the UGV floor map written by :func:`write_run_world`), ``config`` is a
    ``--config`` file (the team settings run_processes writes when they are not the
    defaults)."""
    extra = [] if config is None else ["--config", str(config)]
    return [
        sys.executable,
        "-m",
        "cli.coordinator",
        "--fleet",
        scenario.fleet,
        "--world",
        scenario.world if world is None else world,
        "--expect",
        str(scenario.ugvs + scenario.mavs),
        "--allocator",
        scenario.allocator,
        "--max-iterations",
        str(scenario.max_iterations),
        "--robot-radius-m",
        repr(scenario.robot_radius_m),
        "--result",
        str(result_path),
        *extra,
        "-m",
        "router",
        "-l",
        endpoint,
    ]


def run_processes(
    scenario: ExploreScenario, *, timeout_s: float = 600.0, stop: threading.Event | None = None
) -> RunResult:
    """Run the scenario as one coordinator process plus one process per vehicle.

    ``stop`` (set by a signal handler, say) sends SIGTERM to every process: the coordinator
    ends the run after the current iteration and writes what it has, the agents leave.
    """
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
        team = _team_config(scenario)
        if team != TeamConfig():
            # What the in-process coordinator is given, for the same plans in both modes.
            config = Path(tmp) / "coordinator.toml"
            _write_team_toml(team, config)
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
        return load_result(result_path)


def _wait_for(
    proc: subprocess.Popen[bytes],
    timeout_s: float,
    stop: threading.Event | None,
    everyone: list[subprocess.Popen[bytes]],
) -> int:
    """Wait for ``proc``; on ``stop``, SIGTERM every process once and keep waiting."""
    deadline = time.monotonic() + timeout_s
    signalled = False
    while True:
        try:
            return proc.wait(timeout=0.1)
        except subprocess.TimeoutExpired:
            if time.monotonic() > deadline:
                raise
        if stop is not None and stop.is_set() and not signalled:
            signalled = True
            for other in everyone:
                if other.poll() is None:
                    other.terminate()
