"""The factories of simulated exploring vehicles, used by every launcher and ``tandem-agent``.

A simulated UGV is an :class:`agents.explorer.ExplorerAgent` whose vehicle backend and
range sensor are the simulator's (kinematic motion on the ground truth, a ray-cast laser)
and whose path planner, for the paths the coordinator did not plan or this agent finds
blocked, is the coarse planner for the vehicle's radius (the coordinator's default).

A simulated MAV is an :class:`agents.mav.MavAgent` with the same kinematic vehicle (it moves
in 2-D at the spec's speed; the altitude only matters to its sensors), the down-facing depth
sensor and sonar of :mod:`sims.mav_sensors` (their defaults) in the world's surface field,
and the coarse planner for its radius on its air map. It flies at ``altitude_m``, which must
be above every elevated region of the world (it flies over desks, never into one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from agents.base import AgentConfig
from agents.explorer import ExplorerAgent
from agents.mav import MavAgent
from gridmap.coarse_planner import CoarsePathPlanner
from gridmap.occupancy import OccupancyMap
from protocol.port import BusPort
from sims.elevated_world import ElevatedWorld
from sims.errors import SimError
from sims.laser import LaserConfig
from sims.vehicle import SimLaser, SimMavSensors, SimVehicle

__all__ = [
    "DEFAULT_ALTITUDE_M",
    "SimVehicleSpec",
    "check_mav_altitude",
    "simulated_agent",
    "simulated_explorer",
    "simulated_mav",
]

#: A MAV's flying height when none is given: above office desks and counters (~0.75-1.1 m).
DEFAULT_ALTITUDE_M = 1.5


@dataclass(frozen=True, slots=True, kw_only=True)
class SimVehicleSpec:
    """The physical side of a simulated vehicle: speed, size, laser (UGV) and altitude (MAV)."""

    speed_mps: float = 0.5
    robot_radius_m: float = 0.2
    laser_range_m: float = 8.0
    laser_resolution_deg: float = 1.0
    #: A MAV's flying height above the floor (m); a UGV ignores it.
    altitude_m: float = DEFAULT_ALTITUDE_M

    def __post_init__(self) -> None:
        for name in ("speed_mps", "laser_range_m", "laser_resolution_deg", "altitude_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise SimError(f"{name} must be a finite number > 0, got {value}")
        if not (math.isfinite(self.robot_radius_m) and self.robot_radius_m >= 0):
            raise SimError(
                f"robot_radius_m must be a finite number >= 0, got {self.robot_radius_m}"
            )


def simulated_explorer(
    bus: BusPort,
    config: AgentConfig,
    truth: OccupancyMap,
    start_xy: tuple[float, float],
    spec: SimVehicleSpec,
) -> ExplorerAgent:
    """An explorer driving and sensing in ``truth`` from ``start_xy``.

    Raises:
        SimError: the start is not on a free cell of ``truth``.
    """
    x_m, y_m = start_xy
    if not truth.is_free(x_m, y_m):
        raise SimError(f"start ({x_m}, {y_m}) is not on a free cell of the world")
    vehicle = SimVehicle(
        x_m=x_m, y_m=y_m, speed_mps=spec.speed_mps, step_m=truth.geometry.resolution_m
    )
    laser = LaserConfig(
        range_m=spec.laser_range_m,
        angular_resolution_rad=math.radians(spec.laser_resolution_deg),
    )
    return ExplorerAgent(
        bus,
        config,
        vehicle=vehicle,
        sensor=SimLaser(truth, laser),
        planner=CoarsePathPlanner(spec.robot_radius_m),
    )


def check_mav_altitude(world: ElevatedWorld, altitude_m: float) -> None:
    """Raise SimError unless ``altitude_m`` is above the world's tallest elevated region."""
    tallest = max((r.height_m for r in world.regions), default=0.0)
    if not altitude_m > tallest:
        raise SimError(
            f"a MAV at altitude_m={altitude_m} would fly into the elevated regions of "
            f"{world.name} (the tallest is {tallest} m high): fly higher than {tallest} m"
        )


def simulated_mav(
    bus: BusPort,
    config: AgentConfig,
    world: ElevatedWorld,
    start_xy: tuple[float, float],
    spec: SimVehicleSpec,
) -> MavAgent:
    """A MAV flying in ``world`` at ``spec.altitude_m`` from ``start_xy``.

    Raises:
        SimError: the altitude is not above the world's tallest elevated region, or the
            start is not above a free floor cell (floor or a surface).
        AgentConfigError: ``config.kind`` is not ``"mav"``.
    """
    check_mav_altitude(world, spec.altitude_m)
    x_m, y_m = start_xy
    if not world.floor.is_free(x_m, y_m):
        raise SimError(f"MAV start ({x_m}, {y_m}) is not above a free cell of the world")
    vehicle = SimVehicle(
        x_m=x_m, y_m=y_m, speed_mps=spec.speed_mps, step_m=world.geometry.resolution_m
    )
    return MavAgent(
        bus,
        config,
        vehicle=vehicle,
        sensor=SimMavSensors(world),
        planner=CoarsePathPlanner(spec.robot_radius_m),
        altitude_m=spec.altitude_m,
    )


def simulated_agent(
    bus: BusPort,
    config: AgentConfig,
    world: ElevatedWorld,
    start_xy: tuple[float, float],
    spec: SimVehicleSpec,
) -> ExplorerAgent:
    """The simulated vehicle of ``config.kind`` in ``world``: a UGV drives and scans its
    :meth:`~sims.elevated_world.ElevatedWorld.ugv_occupancy` (desks block it), a MAV flies.

    Raises:
        SimError: see :func:`simulated_explorer` and :func:`simulated_mav`.
    """
    if config.kind == "mav":
        return simulated_mav(bus, config, world, start_xy, spec)
    return simulated_explorer(bus, config, world.ugv_occupancy(), start_xy, spec)
