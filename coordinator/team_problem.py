"""The allocation problem of one UGV+MAV iteration (Dewan et al. 2013 §III-C), from grids.

Given the iteration's agents, goals of both layers and their path costs,
:func:`team_problem` adds what Eq. 6–8 need beyond them:

* **Utility** V(j) (§III-C, :func:`goal_utility`): for a floor goal, the unknown floor cells
  the UGV's laser would cross from there (rays cast to its range through what is not known
  to be occupied, ``utility_rays`` rays, each sample one cell); for a MAV goal, the
  detected-unmapped cells under the depth sensor's footprint; a pocket is worth its size.
* **MAV states** (:class:`MavStatus`): passive or active, and the UGV each pairs with.
* **Visibility** for Eq. 7: line of sight through walls (floor cells occupied and not
  elevated) within ``sight_range_m``, from UGV goals and UGV positions to MAV goals.
* **Rendezvous** costs of the ``ha`` term of Eq. 6: the air distance from each MAV to each
  UGV, from the MAVs' distance fields.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from coordinator.allocation import AllocationProblem, Goal
from coordinator.elevated_goals import POCKET_ID, pocket_sizes, unmapped_surface, walls
from coordinator.iteration_plan import RobotState
from coordinator.team_config import TeamConfig
from coordinator.utility import floor_utility, footprint_utility
from coordinator.visibility import visibility_pairs
from gridmap.distance import DistanceFields
from protocol.grid import GridGeometry

__all__ = ["MavStatus", "goal_utility", "robot_cell", "team_problem"]


@dataclass(frozen=True, slots=True, kw_only=True)
class MavStatus:
    """A MAV as the team planner sees it: its state and the UGV it pairs with (§III-C.2)."""

    state: str
    follows: str


def robot_cell(geometry: GridGeometry, robot: RobotState) -> tuple[int, int]:
    """The grid cell a robot stands on (clamped onto the grid)."""
    ix, iy = geometry.world_to_cell(robot.x_m, robot.y_m)
    return min(max(ix, 0), geometry.width - 1), min(max(iy, 0), geometry.height - 1)


def goal_utility(
    floor: npt.NDArray[np.int8],
    elevated: npt.NDArray[np.int8],
    ugv_goals: list[Goal],
    mav_goals: list[Goal],
    *,
    geometry: GridGeometry,
    team: TeamConfig,
) -> npt.NDArray[np.float64]:
    """V(j) for the floor goals (laser rays) then the MAV goals (footprint; a pocket is
    worth its size)."""
    geo = geometry
    utility = np.concatenate(
        [
            floor_utility(
                floor,
                geo,
                [g.cell for g in ugv_goals],
                range_m=team.ugv_sensor_range_m,
                rays=team.utility_rays,
            ),
            footprint_utility(
                unmapped_surface(floor, elevated),
                [g.cell for g in mav_goals],
                max(1, round(team.footprint_m / geo.resolution_m)),
            )
            if mav_goals
            else np.empty(0),
        ]
    )
    if any(g.frontier_id >= POCKET_ID for g in mav_goals):
        pockets = pocket_sizes(floor, elevated)
        for j, goal in enumerate(mav_goals, start=len(ugv_goals)):
            if goal.frontier_id >= POCKET_ID:
                utility[j] = max(utility[j], float(pockets.get(goal.frontier_id, 0)))
    return utility


def team_problem(
    order: Sequence[RobotState],
    goals: list[Goal],
    costs: npt.NDArray[np.float64],
    utility: npt.NDArray[np.float64],
    *,
    floor: npt.NDArray[np.int8],
    elevated: npt.NDArray[np.int8],
    mavs: Mapping[str, MavStatus],
    fields: DistanceFields | None,
    geometry: GridGeometry,
    team: TeamConfig,
) -> AllocationProblem:
    """The problem of agents ``order`` (UGVs then MAVs) and ``goals`` with their costs and
    utility: MAV states, Eq. 7 visibility pairs and rendezvous costs added when there is a
    MAV."""
    geo = geometry
    kinds = tuple(r.kind if r.kind == "mav" else "ugv" for r in order)
    has_mav = "mav" in kinds
    states = tuple(mavs[r.agent_id].state if r.kind == "mav" else None for r in order)
    follows = tuple(mavs[r.agent_id].follows if r.kind == "mav" else None for r in order)
    ff = cf = rendezvous = None
    if has_mav and goals:
        ff, cf = visibility_pairs(
            walls(floor, elevated),
            resolution_m=geo.resolution_m,
            range_m=team.sight_range_m,
            goals=goals,
            kinds=kinds,
            robot_cells=[robot_cell(geo, r) for r in order],
        )
    if has_mav:
        rendezvous = _rendezvous(order, kinds, fields, geo)
    return AllocationProblem(
        robot_ids=tuple(r.agent_id for r in order),
        kinds=kinds,
        goals=tuple(goals),
        costs_m=costs,
        utility=utility,
        mav_states=states if has_mav else (),
        follows=follows if has_mav else (),
        ff_visible=ff,
        cf_visible=cf,
        min_separation_m=team.min_separation_m,
        rendezvous_m=rendezvous,
    )


def _rendezvous(
    order: Sequence[RobotState],
    kinds: tuple[str, ...],
    fields: DistanceFields | None,
    geometry: GridGeometry,
) -> npt.NDArray[np.float64]:
    """[k, i]: the air distance MAV i flies to UGV k (inf where k is no UGV)."""
    n = len(order)
    out = np.full((n, n), np.inf)
    ugv_rows = [k for k in range(n) if kinds[k] == "ugv"]
    mav_rows = [i for i in range(n) if kinds[i] == "mav"]
    if fields is None or not ugv_rows:
        return out
    ugv_cells = [robot_cell(geometry, order[k]) for k in ugv_rows]
    to_ugvs = fields.costs(ugv_cells)  # (mavs, ugvs)
    for m, i in enumerate(mav_rows):
        for u, k in enumerate(ugv_rows):
            out[k, i] = to_ugvs[m, u]
    return out
