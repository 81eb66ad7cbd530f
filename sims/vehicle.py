"""Simulated vehicle backend and sensors: the sims side of the agents' Protocols."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from agents.backend import VehiclePose
from gridmap.elevated import ElevatedObservation
from gridmap.occupancy import OccupancyMap
from protocol.grid import GridGeometry
from sims.elevated_world import ElevatedWorld
from sims.errors import SimError
from sims.laser import LaserConfig, LaserScanner
from sims.mav_sensors import DepthSensor, DepthSensorConfig, Sonar, SonarConfig
from sims.motion import follow_path

#: Correlation length of the simulated tracking error.
NOISE_CORRELATION_M = 2.0


class SimVehicle:
    """A kinematic vehicle: follows polylines at a set speed on the run's clock."""

    def __init__(
        self,
        *,
        x_m: float,
        y_m: float,
        yaw_rad: float = 0.0,
        speed_mps: float,
        step_m: float,
        position_noise_m: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        """A vehicle at a start pose.

        ``position_noise_m`` is the standard deviation of a tracking error added to every
        pose the vehicle passes (a controller that does not hold the line exactly, as a
        flying MAV does not); it needs ``rng``.
        """
        if not all(math.isfinite(v) for v in (x_m, y_m, yaw_rad)):
            raise SimError(f"start pose must be finite, got ({x_m}, {y_m}, {yaw_rad})")
        if not (math.isfinite(speed_mps) and speed_mps > 0):
            raise SimError(f"speed_mps must be > 0, got {speed_mps}")
        if not (math.isfinite(position_noise_m) and position_noise_m >= 0):
            raise SimError(f"position_noise_m must be >= 0, got {position_noise_m}")
        if position_noise_m > 0 and rng is None:
            raise SimError("position_noise_m > 0 needs an rng (numpy.random.Generator)")
        self._pose = VehiclePose(x_m=x_m, y_m=y_m, yaw_rad=yaw_rad, t_s=0.0)
        self.speed_mps = speed_mps
        self.step_m = step_m
        self.position_noise_m = position_noise_m
        self._rng = rng
        self._error = (0.0, 0.0)

    def pose(self) -> VehiclePose:
        """The current pose."""
        return self._pose

    def move_along(
        self, path_xy: Sequence[tuple[float, float]], *, max_distance_m: float
    ) -> list[VehiclePose]:
        """Drive the polyline for at most ``max_distance_m``."""
        if len(path_xy) < 2:
            return []
        samples = follow_path(
            path_xy,
            speed_mps=self.speed_mps,
            max_distance_m=max_distance_m,
            step_m=self.step_m,
            start_time_s=self._pose.t_s,
        )
        poses = [
            VehiclePose(
                x_m=s.x_m, y_m=s.y_m, yaw_rad=s.yaw_rad, t_s=s.t_s, travelled_m=s.travelled_m
            )
            for s in samples
        ]
        if self.position_noise_m > 0 and self._rng is not None and poses:
            poses = self._perturb(poses, self._rng)
        if poses:
            last = poses[-1]
            self._pose = VehiclePose(x_m=last.x_m, y_m=last.y_m, yaw_rad=last.yaw_rad, t_s=last.t_s)
        return poses

    def _perturb(self, poses: list[VehiclePose], rng: np.random.Generator) -> list[VehiclePose]:
        """Add the tracking error; distances are then measured along the perturbed poses.

        The error is a first-order Gauss–Markov process along the distance driven
        (correlation length ``NOISE_CORRELATION_M``): it wanders smoothly, as a controller's
        cross-track error does, instead of jittering from sample to sample.
        """
        out: list[VehiclePose] = []
        x0, y0, travelled, last = self._pose.x_m, self._pose.y_m, 0.0, 0.0
        for pose in poses:
            a = math.exp(-(pose.travelled_m - last) / NOISE_CORRELATION_M)
            last = pose.travelled_m
            kick = rng.normal(0.0, self.position_noise_m * math.sqrt(1.0 - a * a), size=2)
            self._error = (a * self._error[0] + float(kick[0]), a * self._error[1] + float(kick[1]))
            x, y = pose.x_m + self._error[0], pose.y_m + self._error[1]
            travelled += math.hypot(x - x0, y - y0)
            out.append(
                VehiclePose(x_m=x, y_m=y, yaw_rad=pose.yaw_rad, t_s=pose.t_s, travelled_m=travelled)
            )
            x0, y0 = x, y
        return out


class SimLaser:
    """A laser range finder casting rays through the ground-truth map."""

    def __init__(self, truth: OccupancyMap, config: LaserConfig) -> None:
        self.truth = truth
        self.geometry: GridGeometry = truth.geometry
        self._scanner = LaserScanner(config)

    def observe(
        self, x_m: float, y_m: float, yaw_rad: float
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int8]]:
        """Observed cells from a pose."""
        return self._scanner.scan(self.truth, x_m, y_m, yaw_rad)


class SimMavSensors:
    """A MAV's down-facing depth sensor and horizontal sonar in a world's surface field
    (:mod:`sims.mav_sensors`): one reading holds the depth footprint and the sonar's
    detections (the agents' ``ElevatedSensor``)."""

    def __init__(
        self,
        world: ElevatedWorld,
        *,
        depth: DepthSensorConfig | None = None,
        sonar: SonarConfig | None = None,
    ) -> None:
        self.world = world
        self.geometry: GridGeometry = world.geometry
        self._field = world.surface_field()
        self._depth = DepthSensor(depth)
        self._sonar = Sonar(sonar)

    def observe(self, x_m: float, y_m: float, z_m: float, yaw_rad: float) -> ElevatedObservation:
        """Both sensors' reading from ``(x_m, y_m)`` at ``z_m`` above the floor.

        Raises:
            SensorError: a non-finite pose, off the grid, or not above its cell.
        """
        below = self._depth.observe(self._field, x_m, y_m, z_m)
        around = self._sonar.scan(self._field, x_m, y_m, yaw_rad, z_m)
        return ElevatedObservation(
            geometry=self.geometry,
            indices=below.indices,
            states=below.states,
            heights_m=below.heights_m,
            detected=around.detected,
        )
