"""The Protocols an agent drives: a vehicle, its sensors and a path planner.

Agents know no simulator and no planner implementation: a composition root (the
``tandem-agent`` command, the in-process fleet) passes objects that satisfy these.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from gridmap.elevated import ElevatedObservation
from protocol.grid import GridGeometry


@dataclass(frozen=True, slots=True, kw_only=True)
class VehiclePose:
    """A vehicle's pose in the map frame at a time of the run's clock."""

    x_m: float
    y_m: float
    yaw_rad: float
    t_s: float
    travelled_m: float = 0.0


class VehicleBackend(Protocol):
    """A vehicle that reports its pose and follows a polyline."""

    def pose(self) -> VehiclePose:
        """The current pose."""
        ...

    def move_along(
        self, path_xy: Sequence[tuple[float, float]], *, max_distance_m: float
    ) -> list[VehiclePose]:
        """Drive along ``path_xy`` for at most ``max_distance_m``; return the poses passed.

        ``travelled_m`` of each pose counts from the start of this call.
        """
        ...


class RangeSensor(Protocol):
    """A sensor that observes grid cells from a pose."""

    geometry: GridGeometry

    def observe(
        self, x_m: float, y_m: float, yaw_rad: float
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
        """Observed cells as (sorted flat indices, FREE/OCCUPIED values)."""
        ...


class ElevatedSensor(Protocol):
    """A MAV's sensors of the elevated layer: a down-facing depth sensor and a sonar.

    Dewan et al. 2013 §III-B: the sonar detects elevated regions, the down-facing sensor
    maps the surfaces below the MAV. One reading holds both: the depth footprint's cells
    (``indices``/``states``) and the cells the sonar detected (``detected``).
    """

    geometry: GridGeometry

    def observe(self, x_m: float, y_m: float, z_m: float, yaw_rad: float) -> ElevatedObservation:
        """What the sensors see from ``(x_m, y_m)`` at ``z_m`` above the floor."""
        ...


class PathPlanner(Protocol):
    """Plans a collision-free path for a robot of a given radius on an occupancy grid."""

    #: The robot's radius (m): also what a path planned elsewhere is checked against.
    robot_radius_m: float

    def plan(
        self,
        cells: npt.NDArray[np.int8],
        geometry: GridGeometry,
        start_xy: tuple[float, float],
        goal_xy: tuple[float, float],
    ) -> list[tuple[float, float]] | None:
        """Waypoints from start to goal in the map frame, or None if unreachable."""
        ...


class TargetCamera(Protocol):
    """A camera that reports which known targets are in view from a pose."""

    def capture(self, x_m: float, y_m: float, yaw_rad: float) -> npt.NDArray[np.uint32]:
        """Ids of the targets seen, sorted."""
        ...
