"""One factory for a simulated exploring vehicle, used by every launcher and ``tandem-agent``.

A simulated explorer is an :class:`agents.explorer.ExplorerAgent` whose vehicle backend and
range sensor are the simulator's (kinematic motion on the ground truth, a ray-cast laser)
and whose path planner, for the paths the coordinator did not plan or this agent finds
blocked, is the coarse planner for the vehicle's radius (the coordinator's default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from agents.base import AgentConfig
from agents.explorer import ExplorerAgent
from gridmap.coarse_planner import CoarsePathPlanner
from gridmap.occupancy import OccupancyMap
from protocol.port import BusPort
from sims.errors import SimError
from sims.laser import LaserConfig
from sims.vehicle import SimLaser, SimVehicle

__all__ = ["SimVehicleSpec", "simulated_explorer"]


@dataclass(frozen=True, slots=True, kw_only=True)
class SimVehicleSpec:
    """The physical side of a simulated vehicle: speed, size and laser."""

    speed_mps: float = 0.5
    robot_radius_m: float = 0.2
    laser_range_m: float = 8.0
    laser_resolution_deg: float = 1.0

    def __post_init__(self) -> None:
        for name in ("speed_mps", "laser_range_m", "laser_resolution_deg"):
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
