"""Running an exploration scenario: all sessions in one process, or one process each.

In one process the coordinator opens a router session on a loopback port and every agent a
client session connected to it, each agent on its own thread. With ``processes=True`` the
same scenario runs as ``tandem-coordinator`` plus one ``tandem-agent`` per vehicle, started
with ``subprocess`` (never ``fork`` after a session is open). Both give the same
``iterations`` and ``total_distance_m`` for a seed: sync iterations make the run
independent of timing.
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
from gridmap.occupancy import OccupancyMap
from gridmap.planning import traversable
from protocol.bus import Bus, BusConfig
from protocol.config import load_config
from sims.endpoints import free_loopback_endpoint
from sims.errors import SimError
from sims.simulated import SimVehicleSpec, simulated_explorer
from sims.worlds import load_world

log = logging.getLogger(__name__)

#: Agents' link lease (DESIGN.md "Presence": short, 1-3 s).
AGENT_LEASE_S = 2.0


class FleetError(SimError):
    """A fleet run could not start or did not finish."""


class FleetStoppedError(FleetError):
    """The run was stopped (by a signal, say) before the coordinator had a result to give."""


@dataclass(frozen=True, slots=True, kw_only=True)
class ExploreScenario:
    """One exploration run: the world, the fleet and every parameter that shapes it."""

    world: str
    ugvs: int = 3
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
        if self.ugvs < 1:
            raise FleetError(f"ugvs must be >= 1, got {self.ugvs}")
        if self.starts and len(self.starts) != self.ugvs:
            raise FleetError(f"give {self.ugvs} starts, got {len(self.starts)}")
        if self.seed < 0:
            raise FleetError(f"seed must be >= 0 (numpy seeds are non-negative), got {self.seed}")
        _ = self.vehicle_spec  # validates speed, radius and laser (SimError)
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
    def agent_ids(self) -> list[str]:
        """The vehicles' ids."""
        return [f"ugv{i + 1}" for i in range(self.ugvs)]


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


def _coordinator_config(scenario: ExploreScenario) -> CoordinatorConfig:
    return CoordinatorConfig(
        fleet=scenario.fleet,
        expected_agents=scenario.ugvs,
        max_iterations=scenario.max_iterations,
        exploration=ExplorationConfig(robot_radius_m=scenario.robot_radius_m),
        epoch=1,
    )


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
    truth = load_world(scenario.world)
    starts = resolve_starts(scenario, truth)
    endpoint = endpoint or free_loopback_endpoint()
    spec = scenario.vehicle_spec
    errors: list[BaseException] = []
    stop = stop if stop is not None else threading.Event()

    def agent_main(agent_id: str, start: tuple[float, float]) -> None:
        try:
            config = AgentConfig(
                agent_id=agent_id,
                fleet=scenario.fleet,
                horizon_m=scenario.horizon_m,
                sense_step_m=scenario.sense_step_m,
                epoch=1,
            )
            bus_config = BusConfig(
                mode="client", connect=(endpoint,), shared_memory=False, lease_s=AGENT_LEASE_S
            )
            with Bus(bus_config) as bus:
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
            for a, s in zip(scenario.agent_ids, starts, strict=True)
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
    scenario: ExploreScenario, agent_id: str, start: tuple[float, float], endpoint: str
) -> list[str]:
    """The ``tandem-agent`` command line for one vehicle of the scenario."""
    return [
        sys.executable,
        "-m",
        "cli.agent",
        "--id",
        agent_id,
        "--kind",
        "ugv",
        "--fleet",
        scenario.fleet,
        "--world",
        scenario.world,
        # One word with "=": a negative X would otherwise read as an option.
        f"--start={start[0]!r},{start[1]!r}",
        "--speed-mps",
        repr(scenario.speed_mps),
        "--robot-radius-m",
        repr(scenario.robot_radius_m),
        "--laser-range-m",
        repr(scenario.laser_range_m),
        "--laser-resolution-deg",
        repr(scenario.laser_resolution_deg),
        "--horizon-m",
        repr(scenario.horizon_m),
        "--sense-step-m",
        repr(scenario.sense_step_m),
        "-m",
        "client",
        "-e",
        endpoint,
    ]


def coordinator_argv(scenario: ExploreScenario, endpoint: str, result_path: Path) -> list[str]:
    """The ``tandem-coordinator`` command line for the scenario."""
    return [
        sys.executable,
        "-m",
        "cli.coordinator",
        "--fleet",
        scenario.fleet,
        "--world",
        scenario.world,
        "--expect",
        str(scenario.ugvs),
        "--allocator",
        scenario.allocator,
        "--max-iterations",
        str(scenario.max_iterations),
        "--robot-radius-m",
        repr(scenario.robot_radius_m),
        "--result",
        str(result_path),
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
    truth = load_world(scenario.world)
    starts = resolve_starts(scenario, truth)
    endpoint = free_loopback_endpoint()
    with tempfile.TemporaryDirectory(prefix="tandem-run-") as tmp:
        result_path = Path(tmp) / "result.npz"
        procs = [subprocess.Popen(coordinator_argv(scenario, endpoint, result_path))]
        procs += [
            subprocess.Popen(agent_argv(scenario, a, s, endpoint))
            for a, s in zip(scenario.agent_ids, starts, strict=True)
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
