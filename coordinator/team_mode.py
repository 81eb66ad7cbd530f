"""Team-mode iterations (Dewan et al. 2013 §IV): teams from the UGVs' spread, one IP per team.

Each iteration :class:`TeamModePlanner` builds the UGV graph of Eq. 9–10 from the UGVs'
positions (straight line where two UGVs see each other through the fused map's walls, path
length where a wall hides one from the other), forms teams with
:func:`~coordinator.teams.form_teams` (Eq. 11 trigger and the paper's guess of ``k`` in
``auto`` mode, or a forced ``k``; each MAV in the team of the UGV it follows), and then plans
every team on its own with its own :class:`~coordinator.team_planning.TeamPlanner`, on the
team's own map: the join of the map layers its members' deltas brought
(:class:`MemberMaps`). "Due to breakdown of communication [...] the teams are unable to share
information related to the map structure amongst them" (§VI, Fig. 5): a team may explore
again what another team has mapped, which is the distance overhead the paper measures.

The teams' plans are combined into one :class:`~coordinator.iteration_plan.IterationPlan`:
agents team after team, goals team after team, costs block diagonal (an agent cannot take
another team's goal: ``inf``), so the coordinator sends orders and advances the MAVs' states
exactly as for a centralized plan. A single team made of the whole fleet plans on the fused
map: it is the centralized planner.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Protocol

import numpy as np
import numpy.typing as npt

from coordinator.allocation import Allocation, AllocationProblem, Allocator, Goal
from coordinator.exploration import ExplorationConfig
from coordinator.iteration_plan import CellPath, IterationPlan, RobotState
from coordinator.team_config import TeamConfig
from coordinator.team_graph import UgvGraph, planner_path_lengths, ugv_visibility
from coordinator.team_planning import TeamPlanner
from coordinator.team_problem import MavStatus, robot_cell
from coordinator.teams import TeamAssignment, TeamFormationConfig, form_teams
from gridmap.coarse_planner import CoarsePlanner
from protocol.grid import OCCUPIED, GridGeometry
from protocol.keys import COORD_ID, natural_key

__all__ = ["MemberMaps", "TeamModePlanner", "combine_plans", "team_issuers", "team_leader"]

Grid = npt.NDArray[np.int8]


class MemberMaps(Protocol):
    """The map layers that given senders' deltas brought (the coordinator's per-sender maps)."""

    def joined(self, members: Sequence[str]) -> tuple[Grid, Grid]:
        """(floor, elevated): the join of what ``members`` mapped, UNKNOWN elsewhere."""
        ...


def team_leader(members: Sequence[str], kinds: Mapping[str, str]) -> str:
    """The member that hosts a team's planner: its lowest UGV id (ugv2 before ugv10).

    Deterministic, so every member names the same leader from the same membership; a team
    always has a UGV (MAVs join their UGV's team).
    """
    ugvs = [m for m in members if kinds.get(m, "ugv") != "mav"]
    return min(ugvs or members, key=natural_key)


def team_issuers(teams: TeamAssignment, kinds: Mapping[str, str]) -> dict[int, str]:
    """Team id -> the planner that issues its members' orders (``Assignment.issuer``).

    One team of the whole fleet is planned by the central planner on the fused map
    (:data:`~protocol.keys.COORD_ID`); of several teams each is planned by the planner its
    leader hosts (:func:`team_leader`), as if the centre were out of reach (issue 11).
    """
    if len(teams.team_ids) <= 1:
        return dict.fromkeys(teams.team_ids, COORD_ID)
    return {t: team_leader(teams.members[t], kinds) for t in teams.team_ids}


class TeamModePlanner:
    """Plans iterations team by team; the same ``plan`` interface as :class:`TeamPlanner`.

    Args:
        geometry: the maps' grid.
        config: the floor planner's settings (every team's planner gets them).
        team: the UGV+MAV planning settings (every team's planner gets them).
        formation: how teams are formed.
        maps: the per-member map layers each team plans on.
        on_teams: told every iteration's teams once they are formed.
    """

    def __init__(
        self,
        geometry: GridGeometry,
        config: ExplorationConfig,
        team: TeamConfig | None,
        formation: TeamFormationConfig,
        maps: MemberMaps,
        *,
        on_teams: Callable[[TeamAssignment], None] | None = None,
    ) -> None:
        self.geometry = geometry
        self.config = config
        self.team = team or TeamConfig()
        self.formation = formation
        self.maps = maps
        self.on_teams = on_teams
        #: The planner of the whole fleet: elevated work and cells, and one-team iterations.
        self.central = TeamPlanner(geometry, config, self.team)
        self._planners: dict[int, TeamPlanner] = {}
        self._paths: CoarsePlanner | None = None
        #: The teams of the last plan (None before the first).
        self.assignment: TeamAssignment | None = None

    @property
    def planning_cell_m(self) -> float:
        """The floor planner's cell."""
        return self.central.planning_cell_m

    def elevated_work(self, floor: Grid, elevated: Grid) -> int:
        """MAV frontier and pocket goals of these maps (see :class:`TeamPlanner`)."""
        return self.central.elevated_work(floor, elevated)

    def cell_of(self, robot: RobotState) -> tuple[int, int]:
        """The grid cell a robot stands on (clamped onto the grid)."""
        return robot_cell(self.geometry, robot)

    @property
    def path_cell_m(self) -> float | None:
        """The block side Eq. 10's path lengths are measured on (None: the floor planner's)."""
        cell = self.formation.path_cell_m
        return self.config.planning_cell_m if cell is None else cell

    def prepare_paths(self, floor: Grid) -> CoarsePlanner:
        """The fused floor's path planner (Eq. 10's path lengths), brought up to this map.

        Its blocks are ``formation.path_cell_m`` (the floor planner's own when None): the
        same inflated floor, so the same cells connect, on a graph with ``(block / cell)^2``
        times fewer nodes. The planner is kept between iterations and updated where the map
        changed, so a run pays for the cells its vehicles mapped since the last iteration;
        :meth:`graph` calls this, and a caller may call it earlier to keep the map's
        bookkeeping apart.
        """
        if self._paths is None:
            self._paths = CoarsePlanner(self.geometry, self.config.robot_radius_m, self.path_cell_m)
        self._paths.update(floor)
        return self._paths

    def graph(self, floor: Grid, ugvs: Sequence[RobotState]) -> UgvGraph:
        """Eq. 9–10 on the fused floor: sight through its walls, else the UGV path length.

        Path lengths are computed only for the pairs that do not see each other, from the
        UGVs in such a pair (Eq. 10 uses no other), on the blocks of :attr:`path_cell_m`.
        """
        raw = np.array([(r.x_m, r.y_m) for r in ugvs], dtype=np.float64).reshape(-1, 2)
        xy = _on_grid(self.geometry, raw)
        visible = ugv_visibility(floor == OCCUPIED, self.geometry, xy)
        occluded = ~(visible & visible.T)
        np.fill_diagonal(occluded, False)
        lengths = None
        if bool(occluded.any()):
            lengths = planner_path_lengths(self.prepare_paths(floor), xy, needed=occluded)
        return UgvGraph.from_positions(
            [r.agent_id for r in ugvs], xy, visible=visible, path_lengths_m=lengths
        )

    def plan(
        self,
        floor: Grid,
        elevated: Grid,
        robots: Sequence[RobotState],
        *,
        allocator: Allocator,
        mavs: Mapping[str, MavStatus],
        blacklist_xy: Sequence[tuple[float, float]] = (),
        mav_blacklist_xy: Sequence[tuple[float, float]] = (),
    ) -> IterationPlan:
        """This iteration's teams, one plan per team on its own map, combined."""
        t0 = time.perf_counter()
        ugvs = [r for r in robots if r.kind != "mav"]
        flyers = [r for r in robots if r.kind == "mav"]
        leaders = {r.agent_id: mavs[r.agent_id].follows for r in flyers if r.agent_id in mavs}
        graph = self.graph(floor, ugvs)
        t_graph = time.perf_counter() - t0
        teams = form_teams(graph, leaders, self.formation, previous=self.assignment)
        self.assignment = teams
        if self.on_teams is not None:
            self.on_teams(teams)
        t_teams = time.perf_counter() - t0
        self._planners = {t: p for t, p in self._planners.items() if t in teams.members}
        plans: list[IterationPlan] = []
        for team_id in teams.team_ids:
            members = set(teams.members[team_id])
            mine = [r for r in robots if r.agent_id in members]
            if len(mine) == len(robots):
                planner, team_floor, team_elevated = self.central, floor, elevated
            else:
                planner = self._planners.get(team_id) or TeamPlanner(
                    self.geometry, self.config, self.team
                )
                self._planners[team_id] = planner
                team_floor, team_elevated = self.maps.joined(sorted(members))
            plans.append(
                planner.plan(
                    team_floor,
                    team_elevated,
                    mine,
                    allocator=allocator,
                    mavs={m: s for m, s in mavs.items() if m in members},
                    blacklist_xy=blacklist_xy,
                    mav_blacklist_xy=mav_blacklist_xy,
                )
            )
        plan = plans[0] if len(plans) == 1 else combine_plans(plans)
        # "teams": Eq. 9-11's graph and the partition; "team_graph": the graph's part of it.
        plan.timings_s["teams"] = t_teams
        plan.timings_s["team_graph"] = t_graph
        return plan


def _on_grid(geometry: GridGeometry, xy: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Positions clamped into the grid's extent (a pose on the border rounds off it)."""
    lo_x, lo_y = geometry.origin_x_m, geometry.origin_y_m
    res = geometry.resolution_m
    hi_x = lo_x + (geometry.width - 0.5) * res
    hi_y = lo_y + (geometry.height - 0.5) * res
    lo_x, lo_y = lo_x + 0.5 * res, lo_y + 0.5 * res
    out = xy.copy()
    out[:, 0] = np.clip(out[:, 0], lo_x, hi_x)
    out[:, 1] = np.clip(out[:, 1], lo_y, hi_y)
    return out


def _block(
    parts: Sequence[npt.NDArray[np.float64]], shape: tuple[int, int]
) -> npt.NDArray[np.float64]:
    """Block-diagonal matrix of ``parts``, ``inf`` off the blocks."""
    out = np.full(shape, np.inf)
    r = c = 0
    for part in parts:
        out[r : r + part.shape[0], c : c + part.shape[1]] = part
        r += part.shape[0]
        c += part.shape[1]
    return out


def _block_bool(
    parts: Sequence[npt.NDArray[np.bool_]], shape: tuple[int, int]
) -> npt.NDArray[np.bool_]:
    out = np.zeros(shape, dtype=bool)
    r = c = 0
    for part in parts:
        out[r : r + part.shape[0], c : c + part.shape[1]] = part
        r += part.shape[0]
        c += part.shape[1]
    return out


def _goal_distances(problem: AllocationProblem) -> npt.NDArray[np.float64]:
    if problem.goal_distances_m is not None:
        return problem.goal_distances_m
    xy = np.array([g.xy_m for g in problem.goals], dtype=np.float64).reshape(-1, 2)
    out: npt.NDArray[np.float64] = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=2)
    return out


def combine_problems(problems: Sequence[AllocationProblem]) -> AllocationProblem:
    """One problem of the teams' problems side by side: agents and goals team after team,
    nothing between two teams (costs, rendezvous and goal distances ``inf``, no sight)."""
    robot_ids = tuple(r for p in problems for r in p.robot_ids)
    kinds = tuple(k for p in problems for k in p.kinds)
    goals: tuple[Goal, ...] = tuple(g for p in problems for g in p.goals)
    n_r, n_g = len(robot_ids), len(goals)
    states: list[str | None] = []
    follows: list[str | None] = []
    for p in problems:
        states += list(p.mav_states) or [None if k == "ugv" else "passive" for k in p.kinds]
        follows += list(p.follows) or [None] * len(p.robot_ids)
    utility = np.concatenate(
        [p.utility if p.utility is not None else np.ones(len(p.goals)) for p in problems]
    )
    ff = cf = None
    if any(p.ff_visible is not None for p in problems):
        ff = _block_bool(
            [
                p.ff_visible
                if p.ff_visible is not None
                else np.zeros((len(p.goals), len(p.goals)), dtype=bool)
                for p in problems
            ],
            (n_g, n_g),
        )
    if any(p.cf_visible is not None for p in problems):
        cf = _block_bool(
            [
                p.cf_visible
                if p.cf_visible is not None
                else np.zeros((len(p.robot_ids), len(p.goals)), dtype=bool)
                for p in problems
            ],
            (n_r, n_g),
        )
    rendezvous = None
    if any(p.rendezvous_m is not None for p in problems):
        rendezvous = _block(
            [
                p.rendezvous_m
                if p.rendezvous_m is not None
                else np.full((len(p.robot_ids),) * 2, np.inf)
                for p in problems
            ],
            (n_r, n_r),
        )
    separation = max(p.min_separation_m for p in problems)
    distances = None
    if separation > 0:
        distances = _block([_goal_distances(p) for p in problems], (n_g, n_g))
    return AllocationProblem(
        robot_ids=robot_ids,
        kinds=kinds,
        goals=goals,
        costs_m=_block([p.costs_m for p in problems], (n_r, n_g)),
        utility=utility,
        mav_states=tuple(states) if any(k == "mav" for k in kinds) else (),
        follows=tuple(follows) if any(f is not None for f in follows) else (),
        ff_visible=ff,
        cf_visible=cf,
        min_separation_m=separation,
        goal_distances_m=distances,
        rendezvous_m=rendezvous,
        cost_floor_m=problems[0].cost_floor_m,
    )


def combine_plans(plans: Sequence[IterationPlan]) -> IterationPlan:
    """The teams' plans as one plan (see the module)."""
    problem = combine_problems([p.problem for p in plans])
    goal_of: dict[str, int | None] = {}
    recall: dict[str, str] = {}
    launch: dict[str, str] = {}
    watcher_of: dict[str, str] = {}
    watch: set[int] = set()
    rows: list[tuple[IterationPlan, int]] = []
    offset = 0
    for plan in plans:
        a = plan.allocation
        for robot, goal in a.goal_of.items():
            goal_of[robot] = None if goal is None else goal + offset
        recall |= a.recall
        launch |= a.launch
        watcher_of |= a.watcher_of
        watch |= {j + offset for j in plan.watch_goals}
        rows += [(plan, i) for i in range(len(plan.problem.robot_ids))]
        offset += len(plan.problem.goals)
    allocation = Allocation(
        goal_of=goal_of,
        recall=recall,
        launch=launch,
        watcher_of=watcher_of,
        objective=float(sum(p.allocation.objective for p in plans)),
        build_time_s=sum(p.allocation.build_time_s for p in plans),
        solve_time_s=sum(p.allocation.solve_time_s for p in plans),
    )
    timings: dict[str, float] = {}
    for plan in plans:
        for key, value in plan.timings_s.items():
            timings[key] = timings.get(key, 0.0) + value

    def route(row: int, goal: tuple[int, int]) -> CellPath:
        plan, local = rows[row]
        return None if plan.route is None else plan.route(local, goal)

    return IterationPlan(
        frontiers=tuple(f for p in plans for f in p.frontiers),
        problem=problem,
        allocation=allocation,
        planning_cell_m=plans[0].planning_cell_m,
        timings_s=timings,
        route=route,
        watch_goals=frozenset(watch),
    )
