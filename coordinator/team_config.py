"""The parameters of a UGV+MAV exploration iteration (Dewan et al. 2013 §III) beyond the floor's.

:class:`TeamConfig` holds what :class:`~coordinator.team_planning.TeamPlanner` needs on top
of :class:`~coordinator.exploration.ExplorationConfig`: MAV size and goal sampling, the
sensors' ranges for utility and visibility, the minimum goal separation and the MAV goal
blacklist.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from coordinator.errors import CoordinatorError

__all__ = ["UTILITIES", "TeamConfig"]

#: The goal utilities :class:`TeamConfig` offers.
UTILITIES = ("cells", "uniform")


@dataclass(frozen=True, slots=True, kw_only=True)
class TeamConfig:
    """What the heterogeneous iteration needs beyond :class:`ExplorationConfig`.

    Attributes:
        mav_radius_m: a MAV's radius: air paths keep this far from walls.
        sight_range_m: a UGV sees (and so can track) a MAV within this range, with line of
            sight (Eq. 7; the paper's UGVs carry a Kinect, §V).
        ugv_sensor_range_m: the UGV laser's range, for the floor goals' utility.
        footprint_m: radius of a MAV's depth footprint on a surface, for MAV goals' utility.
        min_separation_m: C of §III-C.3: allotted goals of one layer at least this far apart.
        mav_goal_spacing_m: distance between the goals sampled on one MAV frontier.
        max_mav_goals: most MAV goals per iteration (the paper's frontier-cluster bound).
        utility_rays: rays cast per floor goal for its utility.
        ugv_horizon_m: how far a UGV drives per iteration (the agents' ``horizon_m``): a
            passive MAV follows its UGV that far.
        utility: ``"cells"`` (V = the cells the sensor would see, as §III-C defines it) or
            ``"uniform"`` (V = 1 for every goal: only distance matters).
        mav_blacklist_radius_m: a MAV goal reached (or found unreachable) that is still a
            frontier bans goals this close (smaller than the floor's: a footprint is small).
        max_pocket_m2: the largest enclosed unknown pocket of the floor map a MAV is sent to
            look at (:func:`pocket_goals`); ``pocket_reach_m``: how far from it it may hover.
    """

    mav_radius_m: float = 0.15
    sight_range_m: float = 4.0
    ugv_sensor_range_m: float = 8.0
    footprint_m: float = 0.5
    min_separation_m: float = 1.0
    mav_goal_spacing_m: float = 0.6
    max_mav_goals: int = 40
    utility_rays: int = 32
    ugv_horizon_m: float = 5.0
    utility: str = "cells"
    mav_blacklist_radius_m: float = 0.2
    max_pocket_m2: float = 4.0
    pocket_reach_m: float = 1.5

    def __post_init__(self) -> None:
        for name in (
            "mav_radius_m",
            "sight_range_m",
            "ugv_sensor_range_m",
            "footprint_m",
            "min_separation_m",
            "mav_blacklist_radius_m",
            "max_pocket_m2",
            "pocket_reach_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise CoordinatorError(f"{name} must be a finite number >= 0, got {value}")
        if not (math.isfinite(self.mav_goal_spacing_m) and self.mav_goal_spacing_m > 0):
            raise CoordinatorError(
                f"mav_goal_spacing_m must be a finite number > 0, got {self.mav_goal_spacing_m}"
            )
        if self.max_mav_goals < 1 or self.utility_rays < 1:
            raise CoordinatorError("max_mav_goals and utility_rays must be >= 1")
        if not (math.isfinite(self.ugv_horizon_m) and self.ugv_horizon_m > 0):
            raise CoordinatorError(f"ugv_horizon_m must be > 0, got {self.ugv_horizon_m}")
        if self.utility not in UTILITIES:
            raise CoordinatorError(f"utility must be one of {UTILITIES}, got {self.utility!r}")
