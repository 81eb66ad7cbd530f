"""One UGV+MAV exploration iteration (Dewan et al. 2013 §III): goals of both layers, one program.

The floor side is the existing iteration planner (:mod:`coordinator.exploration`): floor
frontiers, their goals and the UGVs' path costs. This module adds, per §III:

* **MAV frontiers** from the fused elevated layer (values of
  :data:`protocol.messages.DETECTED`): connected groups of cells a sonar found elevated that
  no depth reading has mapped. A group that touches a mapped surface cell is the unmapped
  contour of a blob being mapped: an *active* MAV frontier; a group that touches none is a
  detected but unmapped region: a *passive* MAV frontier (§III-B). Groups are sampled into
  goals every ``goal_spacing_m``, at most ``max_mav_goals`` in all (the paper bounds the
  candidates by clustering; the bound is the parameter).
* **Utility** V(j) (§III-C): for a floor goal, the unknown floor cells the UGV's laser would
  cross from there (rays cast to its range through what is not known to be occupied,
  ``utility_rays`` rays, each sample one cell); for a MAV goal, the detected-unmapped cells
  under the depth sensor's footprint.
* **Air costs** D(i, j) for MAVs: shortest paths on the *air map* (the floor map with every
  cell of the elevated layer >= DETECTED made free: MAVs fly above desks; walls block them).
* **Visibility** for Eq. 7: line of sight through walls (floor cells occupied and not
  elevated) within ``sight_range_m``, from UGV goals and UGV positions to MAV goals.

Everything goes to one :class:`~coordinator.allocation.AllocationProblem` and one allocator
call; the plan's routes give each robot's path from the distance fields already computed
(floor fields for UGVs, air fields for MAVs).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Allocation, AllocationProblem, Allocator, Goal
from coordinator.elevated_goals import (
    POCKET_ID,
    air_map,
    mav_frontier_goals,
    not_near,
    pocket_goals,
    pocket_sizes,
    unmapped_surface,
    walls,
    watch_goals,
)
from coordinator.errors import CoordinatorError
from coordinator.exploration import ExplorationConfig, make_planner
from coordinator.iteration_plan import CellPath, IterationPlan, IterationPlanner, RobotState
from coordinator.utility import floor_utility, footprint_utility
from coordinator.visibility import visibility_pairs
from gridmap.coarse_planner import CoarsePlanner
from gridmap.distance import DistanceFields
from protocol.grid import GridGeometry

__all__ = ["UTILITIES", "MavStatus", "TeamConfig", "TeamPlanner"]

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


class _CostOnly:
    """An allocator that assigns nothing: the floor planner's costs are all that is asked."""

    name = "cost-only"

    def allocate(self, problem: AllocationProblem) -> Allocation:
        return Allocation(goal_of=dict.fromkeys(problem.robot_ids))


@dataclass(frozen=True, slots=True, kw_only=True)
class MavStatus:
    """A MAV as the team planner sees it: its state and the UGV it pairs with (§III-C.2)."""

    state: str
    follows: str


class TeamPlanner:
    """Plans UGV+MAV iterations on one geometry, keeping its grids between iterations."""

    def __init__(
        self,
        geometry: GridGeometry,
        config: ExplorationConfig,
        team: TeamConfig | None = None,
    ) -> None:
        self.geometry = geometry
        self.config = config
        self.team = team or TeamConfig()
        self.floor: IterationPlanner = make_planner(geometry, config)
        self._air: CoarsePlanner | None = None

    @property
    def air(self) -> CoarsePlanner:
        """The MAVs' planner on the air map, built at the first iteration with a MAV (its
        grids cost about 16 bytes a cell: a UGV-only run does not pay for them)."""
        if self._air is None:
            self._air = CoarsePlanner(
                self.geometry, self.team.mav_radius_m, self.config.planning_cell_m
            )
        return self._air

    @property
    def planning_cell_m(self) -> float:
        """The floor planner's cell."""
        return self.floor.planning_cell_m

    def plan(
        self,
        floor: npt.NDArray[np.int8],
        elevated: npt.NDArray[np.int8],
        robots: Sequence[RobotState],
        *,
        allocator: Allocator,
        mavs: Mapping[str, MavStatus],
        blacklist_xy: Sequence[tuple[float, float]] = (),
        mav_blacklist_xy: Sequence[tuple[float, float]] = (),
    ) -> IterationPlan:
        """Goals of both layers, their costs, utilities and visibility, and one allocation.

        The problem's agents are the UGVs then the MAVs, each in the order given; its goals
        the floor frontiers' goals, the UGVs' watch places (one near each MAV goal, from
        which a UGV can see a MAV there: Eq. 7 needs a UGV goal or position that sees it;
        without them a MAV goal far from every floor frontier could never be watched), then
        the MAV goals.

        Raises:
            CoordinatorError: a MAV without its status, or a passive MAV following a robot
                that is no UGV of this iteration.
        """
        geo, team = self.geometry, self.team
        ugvs = [r for r in robots if r.kind != "mav"]
        flyers = [r for r in robots if r.kind == "mav"]
        ugv_ids = {r.agent_id for r in ugvs}
        for r in flyers:
            status = mavs.get(r.agent_id)
            if status is None:
                raise CoordinatorError(f"MAV {r.agent_id} has no state")
            if status.state == "passive" and status.follows not in ugv_ids:
                raise CoordinatorError(
                    f"passive MAV {r.agent_id} follows {status.follows!r}, not a UGV here"
                )
        t0 = time.perf_counter()
        mav_goals: list[Goal] = []
        watch: list[Goal] = []
        if flyers:
            self.air.update(air_map(floor, elevated))
            mav_goals = self._hover_cells(
                mav_frontier_goals(
                    elevated,
                    geo,
                    floor=floor,
                    spacing_m=team.mav_goal_spacing_m,
                    max_goals=team.max_mav_goals,
                    first_id=1_000_000,
                ),
                mav_blacklist_xy,
                reach_m=team.footprint_m,
            )
            room = team.max_mav_goals - len(mav_goals)
            if room > 0:
                mav_goals += self._hover_cells(
                    pocket_goals(floor, elevated, geo, max_area_m2=team.max_pocket_m2)[:room],
                    mav_blacklist_xy,
                    reach_m=team.pocket_reach_m,
                )
            watch = watch_goals(floor, geo, mav_goals, self.config.robot_radius_m)
        base = self.floor.plan(
            floor, ugvs, allocator=_CostOnly(), blacklist_xy=blacklist_xy, extra_goals=watch
        )
        t1 = time.perf_counter()
        ugv_goals = list(base.problem.goals)
        n_floor = len(ugv_goals) - len(watch)
        goals = ugv_goals + mav_goals
        order = ugvs + flyers
        n_u, n_ug = len(ugvs), len(ugv_goals)
        costs = np.full((len(order), len(goals)), np.inf)
        costs[:n_u, :n_ug] = base.problem.costs_m
        fields: DistanceFields | None = None
        if flyers:
            fields = self.air.distances([self.air.start_cell(r.x_m, r.y_m) for r in flyers])
            if mav_goals:
                costs[n_u:, n_ug:] = fields.costs([g.cell for g in mav_goals])
        t2 = time.perf_counter()
        # An allocator that ignores V (nearest) is spared its cost (most of a building-scale
        # iteration's planning: a ray cast per goal).
        wants_v = getattr(allocator, "uses_utility", True) and team.utility != "uniform"
        utility = np.ones(len(goals))
        if wants_v:
            utility = self._utility(floor, elevated, ugv_goals, mav_goals)
        utility[n_floor:n_ug] = 0.0  # a watch place is worth only the MAV goal it enables
        problem = self._problem(
            order, goals, costs, utility, floor=floor, elevated=elevated, mavs=mavs, fields=fields
        )
        t3 = time.perf_counter()
        allocation = allocator.allocate(problem)
        t4 = time.perf_counter()
        floor_route = base.route

        def route(row: int, goal: tuple[int, int]) -> CellPath:
            if row < n_u:
                return None if floor_route is None else floor_route(row, goal)
            return None if fields is None else self.air.path(fields, row - n_u, goal)

        timings = {k: v for k, v in base.timings_s.items() if k != "allocation"}
        timings.update(floor=t1 - t0, air=t2 - t1, utility=t3 - t2, allocation=t4 - t3)
        return IterationPlan(
            frontiers=base.frontiers,
            problem=problem,
            allocation=allocation,
            planning_cell_m=base.planning_cell_m,
            timings_s=timings,
            route=route,
            watch_goals=frozenset(range(n_floor, n_ug)),
        )

    def _hover_cells(
        self, goals: list[Goal], blacklist_xy: Sequence[tuple[float, float]], *, reach_m: float
    ) -> list[Goal]:
        """MAV goals moved to the nearest cell a MAV may hover over (its radius clear of
        walls) within ``reach_m`` (the depth footprint for a frontier, so it still covers
        the frontier cell); goals with none, or near a blacklisted place, are dropped; one
        goal per hover cell."""
        out: list[Goal] = []
        seen: set[tuple[int, int]] = set()
        for goal in goals:
            cell = self.air.nearest_passable(goal.cell, max_distance_m=reach_m)
            if cell is None or cell in seen:
                continue
            seen.add(cell)
            xy = self.geometry.cell_to_world(*cell)
            out.append(Goal(frontier_id=goal.frontier_id, cell=cell, xy_m=xy, kind=goal.kind))
        return not_near(out, blacklist_xy, self.team.mav_blacklist_radius_m)

    def _utility(
        self,
        floor: npt.NDArray[np.int8],
        elevated: npt.NDArray[np.int8],
        ugv_goals: list[Goal],
        mav_goals: list[Goal],
    ) -> npt.NDArray[np.float64]:
        """V(j) for the floor goals (laser rays) then the MAV goals (footprint; a pocket is
        worth its size)."""
        team, geo = self.team, self.geometry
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
                ),
            ]
        )
        if any(g.frontier_id >= POCKET_ID for g in mav_goals):
            pockets = pocket_sizes(floor, elevated)
            for j, goal in enumerate(mav_goals, start=len(ugv_goals)):
                if goal.frontier_id >= POCKET_ID:
                    utility[j] = max(utility[j], float(pockets.get(goal.frontier_id, 0)))
        return utility

    def elevated_work(self, floor: npt.NDArray[np.int8], elevated: npt.NDArray[np.int8]) -> int:
        """MAV frontier and pocket goals of these maps, before any MAV's reach is known."""
        team = self.team
        frontier = mav_frontier_goals(
            elevated,
            self.geometry,
            floor=floor,
            spacing_m=team.mav_goal_spacing_m,
            max_goals=team.max_mav_goals,
        )
        pockets = pocket_goals(floor, elevated, self.geometry, max_area_m2=team.max_pocket_m2)
        return len(frontier) + len(pockets)

    def cell_of(self, robot: RobotState) -> tuple[int, int]:
        """The grid cell a robot stands on (clamped onto the grid)."""
        return self._ugv_cell(robot)

    def _ugv_cell(self, robot: RobotState) -> tuple[int, int]:
        geo = self.geometry
        ix, iy = geo.world_to_cell(robot.x_m, robot.y_m)
        return min(max(ix, 0), geo.width - 1), min(max(iy, 0), geo.height - 1)

    def _problem(
        self,
        order: Sequence[RobotState],
        goals: list[Goal],
        costs: npt.NDArray[np.float64],
        utility: npt.NDArray[np.float64],
        *,
        floor: npt.NDArray[np.int8],
        elevated: npt.NDArray[np.int8],
        mavs: Mapping[str, MavStatus],
        fields: DistanceFields | None,
    ) -> AllocationProblem:
        team, geo = self.team, self.geometry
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
                robot_cells=[self._ugv_cell(r) for r in order],
            )
        if has_mav:
            rendezvous = self._rendezvous(order, kinds, fields)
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
        self, order: Sequence[RobotState], kinds: tuple[str, ...], fields: DistanceFields | None
    ) -> npt.NDArray[np.float64]:
        """[k, i]: the air distance MAV i flies to UGV k (inf where k is no UGV)."""
        n = len(order)
        out = np.full((n, n), np.inf)
        ugv_rows = [k for k in range(n) if kinds[k] == "ugv"]
        mav_rows = [i for i in range(n) if kinds[i] == "mav"]
        if fields is None or not ugv_rows:
            return out
        ugv_cells = [self._ugv_cell(order[k]) for k in ugv_rows]
        to_ugvs = fields.costs(ugv_cells)  # (mavs, ugvs)
        for m, i in enumerate(mav_rows):
            for u, k in enumerate(ugv_rows):
                out[k, i] = to_ugvs[m, u]
        return out
