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
* **Air costs** D(i, j) for MAVs: shortest paths on the *air map* (the floor map with every
  cell of the elevated layer >= DETECTED made free: MAVs fly above desks; walls block them).

Utility, visibility and rendezvous costs are added by
:func:`~coordinator.team_problem.team_problem`; everything goes to one
:class:`~coordinator.allocation.AllocationProblem` and one allocator call; the plan's routes
give each robot's path from the distance fields already computed (floor fields for UGVs,
air fields for MAVs). The parameters are :class:`~coordinator.team_config.TeamConfig`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Allocation, AllocationProblem, Allocator, Goal
from coordinator.elevated_goals import (
    air_map,
    mav_frontier_goals,
    not_near,
    pocket_goals,
    watch_goals,
)
from coordinator.errors import CoordinatorError
from coordinator.exploration import ExplorationConfig, make_planner
from coordinator.iteration_plan import CellPath, IterationPlan, IterationPlanner, RobotState
from coordinator.team_config import TeamConfig
from coordinator.team_problem import MavStatus, goal_utility, robot_cell, team_problem
from gridmap.coarse_planner import CoarsePlanner
from gridmap.distance import DistanceFields
from protocol.grid import GridGeometry

__all__ = ["TeamPlanner"]


class _CostOnly:
    """An allocator that assigns nothing: the floor planner's costs are all that is asked."""

    name = "cost-only"

    def allocate(self, problem: AllocationProblem) -> Allocation:
        return Allocation(goal_of=dict.fromkeys(problem.robot_ids))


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
            utility = goal_utility(floor, elevated, ugv_goals, mav_goals, geometry=geo, team=team)
        utility[n_floor:n_ug] = 0.0  # a watch place is worth only the MAV goal it enables
        problem = team_problem(
            order,
            goals,
            costs,
            utility,
            floor=floor,
            elevated=elevated,
            mavs=mavs,
            fields=fields,
            geometry=geo,
            team=team,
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
        return robot_cell(self.geometry, robot)
