"""Executing a watchman plan with simulated robots over the bus (thesis Table 2.2).

The plan's tours become :class:`~protocol.messages.Route` messages; one router session
hosts the inspection coordinator and every robot is a client session on its own thread
with a kinematic vehicle and a simulated camera that checks line of sight, range and field
of view against the environment. The run reports planned vs travelled length per robot
and which targets the cameras actually saw.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from agents.base import AgentConfig
from agents.inspector import InspectionAgent
from coordinator.services.inspection import (
    InspectionCoordinator,
    InspectionRun,
    InspectionServiceConfig,
)
from coordinator.watchman import InspectionProblem, Viewpoint, WatchmanPlan
from coordinator.watchman.problem import sees
from protocol.bus import Bus
from protocol.bus_config import BusConfig
from protocol.messages import Route
from sims.endpoints import free_loopback_endpoint
from sims.errors import SimError
from sims.vehicle import SimVehicle


class SimCamera:
    """A camera over the inspection problem's environment and targets."""

    def __init__(self, problem: InspectionProblem) -> None:
        self.problem = problem

    def capture(self, x_m: float, y_m: float, yaw_rad: float) -> npt.NDArray[np.uint32]:
        """Targets in view from the pose (line of sight, range, field of view)."""
        here = Viewpoint(x_m=x_m, y_m=y_m, heading_rad=yaw_rad)
        env, camera = self.problem.environment, self.problem.camera
        seen = [i for i, t in enumerate(self.problem.targets) if sees(env, camera, here, t)]
        return np.array(seen, dtype=np.uint32)


def routes_from_plan(problem: InspectionProblem, plan: WatchmanPlan) -> dict[str, Route]:
    """One Route per robot: its path, with a camera stop at each of its viewpoints."""
    routes: dict[str, Route] = {}
    for r, (tour, path) in enumerate(zip(plan.tours, plan.paths, strict=True)):
        stops: list[int] = []
        cursor = 0
        for vid in tour:
            v = problem.viewpoints[vid]
            for k in range(cursor, len(path)):
                if math.dist(path[k], v.xy) < 1e-9:
                    stops.append(k)
                    cursor = k
                    break
            else:
                raise SimError(f"robot {r}'s path does not pass viewpoint {vid}")
        routes[f"robot{r + 1}"] = Route(
            plan_id=0,
            agent_id=f"robot{r + 1}",
            path_xy=np.array(path, dtype=np.float64).reshape(-1, 2),
            stops=np.array(stops, dtype=np.uint32),
            stop_yaw_rad=np.array([problem.viewpoints[v].heading_rad for v in tour]),
            stop_ids=np.array(tour, dtype=np.uint32),
        )
    return routes


#: Largest simulated tracking error (std dev) accepted, in metres.
MAX_POSITION_NOISE_M = 0.5


@dataclass(frozen=True, slots=True, kw_only=True)
class InspectionScenario:
    """How the fleet executes a plan."""

    speed_mps: float = 1.0
    fleet: str = "inspect"
    kind: str = "mav"
    position_noise_m: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        # Checked here: a bad value raised inside a robot thread would surface only as a
        # join timeout of the coordinator.
        if not (math.isfinite(self.speed_mps) and self.speed_mps > 0):
            raise SimError(f"speed_mps must be a finite number > 0, got {self.speed_mps}")
        if not (math.isfinite(self.position_noise_m) and self.position_noise_m >= 0):
            raise SimError(
                f"position_noise_m must be a finite number >= 0, got {self.position_noise_m}"
            )
        if self.position_noise_m > MAX_POSITION_NOISE_M:
            # The simulated tracking error is not bounded by walls: a larger one would
            # drive the robot through them and report targets no camera could see.
            raise SimError(
                f"position_noise_m must be <= {MAX_POSITION_NOISE_M} m (a tracking error, "
                f"not a wander), got {self.position_noise_m}"
            )
        if self.kind not in ("ugv", "mav"):
            raise SimError(f"kind must be 'ugv' or 'mav', got {self.kind!r}")


def execute_plan(
    problem: InspectionProblem,
    plan: WatchmanPlan,
    scenario: InspectionScenario,
    *,
    watch: Callable[[Bus], contextlib.AbstractContextManager[object]] | None = None,
) -> InspectionRun:
    """Fly/drive the plan with one simulated robot per tour, in this process.

    ``watch`` is entered with the fleet's router session before any robot starts and left
    after the run (a bus recorder: it sees every message of the run).
    """
    routes = routes_from_plan(problem, plan)
    robot_index = {agent: i for i, agent in enumerate(routes)}
    endpoint = free_loopback_endpoint()
    errors: list[BaseException] = []
    stop = threading.Event()

    def robot_main(agent_id: str, route: Route) -> None:
        try:
            x, y = (float(v) for v in route.path_xy[0])
            vehicle = SimVehicle(
                x_m=x,
                y_m=y,
                speed_mps=scenario.speed_mps,
                step_m=0.1,
                position_noise_m=scenario.position_noise_m,
                rng=np.random.default_rng([scenario.seed, robot_index[agent_id]]),
            )
            config = AgentConfig(
                agent_id=agent_id,
                kind=scenario.kind,  # type: ignore[arg-type]
                fleet=scenario.fleet,
                epoch=1,
            )
            with Bus(BusConfig(mode="client", connect=(endpoint,), shared_memory=False)) as bus:
                InspectionAgent(bus, config, vehicle=vehicle, camera=SimCamera(problem)).run(stop)
        except BaseException as exc:  # reported by the caller, never lost in a thread
            errors.append(exc)
            stop.set()

    service = InspectionServiceConfig(fleet=scenario.fleet)
    with (
        Bus(BusConfig(mode="router", listen=(endpoint,), shared_memory=False)) as bus,
        watch(bus) if watch is not None else contextlib.nullcontext(),
    ):
        threads = [
            threading.Thread(target=robot_main, args=(a, r), daemon=True) for a, r in routes.items()
        ]
        for thread in threads:
            thread.start()
        try:
            run = InspectionCoordinator(bus, service, routes).run(stop)
        finally:
            stop.set()
            for thread in threads:
                thread.join(timeout=10)
    if errors:
        raise SimError(f"a robot failed: {errors[0]!r}") from errors[0]
    return run
