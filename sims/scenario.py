"""An exploration scenario: the world, the fleet and every parameter that shapes a run.

A scenario with ``mavs`` > 0 adds MAVs ``mav1..mavM`` (Dewan et al. 2013: UGVs map the floor,
MAVs the surfaces above desks and tables). MAV i is paired with UGV ((i - 1) mod N) + 1 (it
follows that UGV while passive); the world is :func:`scenario_world` (any map or world file,
furnished with ``furnish`` desks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from coordinator.teams import TeamError, TeamFormationConfig
from protocol.config import load_config
from sims.comm import CommSpec, CommSpecError
from sims.elevated_world import ElevatedWorld
from sims.fleet_errors import FleetError
from sims.run_world import build_world
from sims.simulated import DEFAULT_ALTITUDE_M, SimVehicleSpec

__all__ = ["ExploreScenario", "scenario_world"]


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
    #: ``off`` (one central planner), ``auto`` (Dewan et al. 2013 §IV) or a number of teams.
    teams: str = "off"
    #: The communication model, ``ideal`` or e.g. ``range:8,loss:0.1`` (sims.comm's grammar).
    comm: str = "ideal"
    #: UGVs farther apart than this are guessed to be in different teams (``auto``); None:
    #: the comm range, or 20 m without one.
    team_split_m: float | None = None
    #: How long the coordinator waits for an iteration's reports (a lost report is waited
    #: for this long: simulated drives take no wall time, so tests with loss set it short).
    report_timeout_s: float = 30.0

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
        _ = self.team_formation  # validates teams and team_split_m (FleetError)
        _ = self.vehicle_spec  # validates speed, radius and laser (SimError)
        _ = self.mav_spec  # validates the MAVs' radius and altitude (SimError)
        for name in ("horizon_m", "sense_step_m", "report_timeout_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise FleetError(f"{name} must be a finite number > 0, got {value}")

    @classmethod
    def from_file(cls, path: str | Path) -> ExploreScenario:
        """Load from a TOML file of field names (missing keys keep their defaults)."""
        return load_config(cls, path)

    @property
    def comm_spec(self) -> CommSpec:
        """The parsed ``comm`` (FleetError when it does not parse)."""
        try:
            return CommSpec.parse(self.comm)
        except CommSpecError as exc:
            raise FleetError(f"comm: {exc}") from None

    @property
    def team_formation(self) -> TeamFormationConfig:
        """How the coordinator forms teams (FleetError for a bad ``teams``)."""
        split = self.team_split_m
        if split is None:
            split = self.comm_spec.range_m or TeamFormationConfig().split_distance_m
        try:
            return TeamFormationConfig.from_option(
                self.teams, split_distance_m=split, seed=self.seed
            )
        except TeamError as exc:
            raise FleetError(f"teams: {exc}") from None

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
